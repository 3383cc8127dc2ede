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
target_link_libraries(qcar_diagnose
  PUBLIC qcar::config qcar::plant qcar::recorder qcar::road
  PRIVATE qcar::cli qcar::report Ceres::ceres nlohmann_json::nlohmann_json fmt::fmt CLI11::CLI11 Threads::Threads)
set_target_properties(qcar_diagnose PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(BUILD_TESTING)
  add_executable(diagnose_stats_test test/stats_test.cpp)
  target_link_libraries(diagnose_stats_test PRIVATE qcar::diagnose GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(diagnose_stats_test PROPERTIES LABELS diagnose)

  add_executable(diagnose_pipeline_test test/pipeline_test.cpp)
  target_link_libraries(diagnose_pipeline_test PRIVATE qcar::diagnose qcar::sim qcar::cli CLI11::CLI11
                        nlohmann_json::nlohmann_json GTest::gtest_main)
  gtest_discover_tests(diagnose_pipeline_test PROPERTIES LABELS diagnose TIMEOUT 300)

  # Hidden-effect tests: each generates a record and runs a full diagnosis
  # (tens of seconds each on 2 cores); label diagnose_slow
  # (`ctest -L diagnose` runs every diagnose test, `-LE diagnose_slow` skips these).
  add_executable(diagnose_hidden_effect_test test/hidden_effect_test.cpp)
  target_link_libraries(diagnose_hidden_effect_test PRIVATE qcar::diagnose GTest::gtest_main)
  gtest_discover_tests(diagnose_hidden_effect_test DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS diagnose_slow TIMEOUT 600)
endif()

# Benchmark of a full diagnosis (issue 5, item 10); also a scenario driver.
add_executable(diagnose_bench bench/diagnose_bench.cpp)
target_link_libraries(diagnose_bench PRIVATE qcar::diagnose CLI11::CLI11 fmt::fmt)

if(BUILD_TESTING)
  # Data from an independent small simulator (its own RK4 of the 1/4-car and
  # effect forms the catalogue does not have), issue 13; one binary, one
  # CTest test per case so `ctest -j2` runs them in parallel. Label
  # diagnose_independent (`ctest -L diagnose` matches it too).
  add_executable(diagnose_independent_test test/independent_test.cpp)
  target_link_libraries(diagnose_independent_test PRIVATE qcar::diagnose fmt::fmt GTest::gtest_main)
  gtest_discover_tests(diagnose_independent_test DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS diagnose_independent TIMEOUT 300)
endif()
