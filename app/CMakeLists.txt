# qcar::app - the `qcar` command: the in-process subcommands (design,
# simulate, paper, compare-laws) and the DDS launchers (run, latency, run
# --hosts netns); the scenario file, the run page and the paper page. The
# executable is a thin main that registers every library's commands.
add_library(qcar_app
  src/cmd_simulate.cpp
  src/cmd_paper.cpp
  src/cmd_design.cpp
  src/cmd_run.cpp
  src/cmd_latency.cpp
  src/scenario.cpp
  src/cmd_compare_laws.cpp
  src/run_hosts.cpp
  src/run_report.cpp
  src/paper_report.cpp
  src/cli_util.cpp)
add_library(qcar::app ALIAS qcar_app)
target_include_directories(qcar_app PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_app
  PUBLIC qcar::cli qcar::sim
  PRIVATE qcar::idl qcar::node qcar::security qcar::hosts qcar::recorder qcar::report
          CLI11::CLI11 fmt::fmt toml11::toml11 Eigen3::Eigen nlohmann_json::nlohmann_json)

add_executable(qcar src/main.cpp)
target_link_libraries(qcar PRIVATE qcar::app qcar::campaign qcar::cli qcar::recorder_cli qcar::diagnose qcar::security qcar::hosts_cli
                                   CLI11::CLI11 fmt::fmt)
set_target_properties(qcar PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
