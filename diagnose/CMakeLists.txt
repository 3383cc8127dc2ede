# qcar::diagnose - what the simulation gets wrong, its cause, the extended
# model and the held-out gain (issue 5). Physics and statistics only: no DDS.
find_package(Threads REQUIRED)
add_library(qcar_diagnose
  src/stats.cpp
  src/replay.cpp
  src/catalogue.cpp
  src/fit.cpp
  src/diagnose.cpp
  src/json.cpp
  src/report.cpp
  src/generate.cpp
  src/cli.cpp)
add_library(qcar::diagnose ALIAS qcar_diagnose)
target_include_directories(qcar_diagnose PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# Only the header-only qcar::sim::UsageError of sim/cli.h: qcar_sim links
# this library for its subcommand, so a link back would be a cycle.
target_include_directories(qcar_diagnose PRIVATE ${PROJECT_SOURCE_DIR}/sim/include)
target_link_libraries(qcar_diagnose
  PUBLIC qcar::config qcar::plant qcar::recorder qcar::road
  PRIVATE Ceres::ceres nlohmann_json::nlohmann_json fmt::fmt CLI11::CLI11 Threads::Threads)
set_target_properties(qcar_diagnose PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(BUILD_TESTING)
  add_executable(diagnose_stats_test test/stats_test.cpp)
  target_link_libraries(diagnose_stats_test PRIVATE qcar::diagnose GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(diagnose_stats_test PROPERTIES LABELS "diagnose;unit")
endif()

# Benchmark of a full diagnosis (issue 5, item 10); also a scenario driver.
add_executable(diagnose_bench bench/diagnose_bench.cpp)
target_link_libraries(diagnose_bench PRIVATE qcar::diagnose CLI11::CLI11 fmt::fmt)
