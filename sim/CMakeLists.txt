# qcar::sim - closed-loop and open-loop runs in one process, the paper's
# comparisons; and the `qcar` executable (thin main + one file per subcommand).
add_library(qcar_sim
  src/closed_loop.cpp
  src/open_loop.cpp
  src/paper.cpp
  src/paper_report.cpp
  src/run_report.cpp
  src/cli_util.cpp
  src/iso2631.cpp
  src/compare_laws.cpp)
add_library(qcar::sim ALIAS qcar_sim)
target_include_directories(qcar_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_sim
  PUBLIC qcar::config qcar::plant qcar::road qcar::controller qcar::recorder qcar::loop nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt Eigen3::Eigen qcar::report)

add_executable(qcar
  src/main.cpp
  src/cmd_simulate.cpp
  src/cmd_paper.cpp
  src/cmd_design.cpp
  src/cmd_run.cpp
  src/cmd_latency.cpp
  src/scenario.cpp
  src/cmd_compare_laws.cpp
  src/run_hosts.cpp)
target_link_libraries(qcar PRIVATE qcar::sim CLI11::CLI11 fmt::fmt)
# DDS subcommands (qcar run, qcar latency): launch and measure the DDS processes.
target_link_libraries(qcar PRIVATE qcar::idl qcar::node toml11::toml11)
# qcar record ... and qcar diagnose ...
target_link_libraries(qcar PRIVATE qcar::recorder_cli qcar::diagnose)
# qcar keys ..., and --secure for qcar run / qcar latency
target_link_libraries(qcar PRIVATE qcar::security)
# qcar hosts ... and qcar run --hosts netns (network namespaces, issue 11)
target_link_libraries(qcar PRIVATE qcar::hosts qcar::hosts_cli)
set_target_properties(qcar PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")

if(BUILD_TESTING)
  add_executable(sim_test test/sim_test.cpp test/compare_laws_test.cpp)
  target_link_libraries(sim_test PRIVATE qcar::sim GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(sim_test DISCOVERY_TIMEOUT 60)
endif()
