# qcar::cli - what every tool's command line shares (UsageError, exit codes,
# the common options, --json, the parameter set of --params/--preset, atomic
# output). No DDS, no physics beyond loading the parameter file.
add_library(qcar_cli src/cli.cpp src/realtime.cpp)
add_library(qcar::cli ALIAS qcar_cli)
target_include_directories(qcar_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_cli PUBLIC qcar::config PRIVATE CLI11::CLI11 fmt::fmt)
set_target_properties(qcar_cli PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(BUILD_TESTING)
  add_executable(cli_test test/cli_test.cpp)
  target_link_libraries(cli_test PRIVATE qcar::cli CLI11::CLI11 GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(cli_test)
endif()
