# qcar::live's tests: the server core with a real WebSocket client on
# loopback (live_test), and qcar-live beside real runs (live_run_test: a port
# in use, bad options, a stalled client against a lockstep run's bit-for-bit
# result and a real-time run's deadline misses).
include(GoogleTest)
add_executable(live_test live_test.cpp)
target_link_libraries(live_test PRIVATE qcar::live nlohmann_json::nlohmann_json GTest::gtest_main)
gtest_discover_tests(live_test DISCOVERY_TIMEOUT 60 TEST_PREFIX "live." PROPERTIES TIMEOUT 60)

add_executable(live_run_test live_run_test.cpp)
target_include_directories(live_run_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(live_run_test PRIVATE qcar::test_support
  qcar::live qcar::sim qcar::recorder qcar::config fmt::fmt nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(live_run_test PRIVATE
  QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  QCAR_PROFILES_FILE="${QCAR_DATA_DIR}/qcar_profiles.xml")
add_dependencies(live_run_test qcar-live qcar-plant qcar-road qcar-controller)
if(TARGET qcar)
  add_dependencies(live_run_test qcar)
endif()
# Timing-sensitive (real processes, a real-time run's deadline misses): run alone.
gtest_discover_tests(live_run_test DISCOVERY_TIMEOUT 60 TEST_PREFIX "live." PROPERTIES TIMEOUT 240 RUN_SERIAL TRUE)
