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
  PRIVATE qcar::cli qcar::sim qcar::config qcar::controller qcar::plant qcar::road qcar::report
          toml11::toml11 fmt::fmt CLI11::CLI11 Eigen3::Eigen)
# The `qcar` executable (app/) registers the campaign subcommand from here.

if(BUILD_TESTING)
  include(GoogleTest)
  add_executable(campaign_test test/campaign_test.cpp)
  target_link_libraries(campaign_test PRIVATE qcar::campaign qcar::config GTest::gtest_main)
  target_compile_definitions(campaign_test PRIVATE QCAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  gtest_discover_tests(campaign_test PROPERTIES LABELS campaign)

  # The real executable end to end (and the report in headless Chromium).
  add_executable(campaign_cli_test test/campaign_cli_test.cpp)
  target_include_directories(campaign_cli_test PRIVATE ${PROJECT_SOURCE_DIR}/report/test)
  target_link_libraries(campaign_cli_test PRIVATE qcar::test_support nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_definitions(campaign_cli_test PRIVATE QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
                             QCAR_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # run campaigns start the DDS processes.
  add_dependencies(campaign_cli_test qcar qcar-plant qcar-road qcar-controller qcar-recorder)
  gtest_discover_tests(campaign_cli_test DISCOVERY_TIMEOUT 60 PROPERTIES LABELS campaign TIMEOUT 300)
endif()

# A real Slurm: a one-node cluster on this machine (as root), started and
# stopped by a CTest fixture around the slurm-labelled tests.
if(BUILD_TESTING)
  set(QCAR_SLURM_DIR "${CMAKE_CURRENT_BINARY_DIR}/slurm-cluster")
  add_test(NAME campaign_slurm_cluster_start
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test/slurm_cluster.sh start ${QCAR_SLURM_DIR})
  add_test(NAME campaign_slurm_cluster_stop
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test/slurm_cluster.sh stop ${QCAR_SLURM_DIR})
  set_tests_properties(campaign_slurm_cluster_start PROPERTIES FIXTURES_SETUP campaign_slurm LABELS slurm TIMEOUT 120)
  set_tests_properties(campaign_slurm_cluster_stop PROPERTIES FIXTURES_CLEANUP campaign_slurm LABELS slurm TIMEOUT 60)

  add_executable(campaign_slurm_test test/slurm_test.cpp)
  target_link_libraries(campaign_slurm_test PRIVATE qcar::test_support nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_definitions(campaign_slurm_test PRIVATE QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  add_dependencies(campaign_slurm_test qcar)
  gtest_discover_tests(campaign_slurm_test DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS slurm FIXTURES_REQUIRED campaign_slurm TIMEOUT 300 RUN_SERIAL TRUE
                                  ENVIRONMENT "SLURM_CONF=${QCAR_SLURM_DIR}/slurm.conf")
endif()
