# Benchmarks (Google Benchmark) and the accuracy test behind their tolerances.
add_executable(plant_bench plant_bench.cpp)
target_link_libraries(plant_bench PRIVATE qcar::plant qcar::road qcar::controller qcar::config qcar::loop
                                          benchmark::benchmark)

if(BUILD_TESTING)
  add_executable(bench_accuracy_test accuracy_test.cpp)
  target_link_libraries(bench_accuracy_test PRIVATE qcar::plant qcar::road qcar::controller qcar::loop
                                                    qcar::config GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(bench_accuracy_test)
endif()
