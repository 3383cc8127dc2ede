# qcar::campaign - parameter sweeps and Monte Carlo studies (docs/campaign.md):
# campaign files, designs, the local and Slurm engines, the aggregate.
add_library(qcar_campaign
  src/spec.cpp
  src/design.cpp
  src/runner.cpp
  src/local.cpp
  src/slurm.cpp
  src/aggregate.cpp
  src/cli.cpp)
add_library(qcar::campaign ALIAS qcar_campaign)
target_include_directories(qcar_campaign PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_campaign
  PUBLIC nlohmann_json::nlohmann_json
  PRIVATE qcar::sim qcar::config qcar::controller qcar::plant qcar::road qcar::report
          toml11::toml11 fmt::fmt CLI11::CLI11 Eigen3::Eigen)
# The `qcar` executable is defined in sim/; its campaign subcommand is here.
target_link_libraries(qcar PRIVATE qcar::campaign)

if(BUILD_TESTING)
  include(GoogleTest)
  add_executable(campaign_test test/campaign_test.cpp)
  target_link_libraries(campaign_test PRIVATE qcar::campaign qcar::config GTest::gtest_main)
  target_compile_definitions(campaign_test PRIVATE QCAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(campaign_test PROPERTIES LABELS campaign)

  # The real executable end to end (and the report in headless Chromium).
  add_executable(campaign_cli_test test/campaign_cli_test.cpp)
  target_include_directories(campaign_cli_test PRIVATE ${PROJECT_SOURCE_DIR}/report/test)
  target_link_libraries(campaign_cli_test PRIVATE nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_definitions(campaign_cli_test PRIVATE QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  add_dependencies(campaign_cli_test qcar)
  gtest_discover_tests(campaign_cli_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS campaign TIMEOUT 300)
endif()
