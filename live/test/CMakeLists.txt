# qcar::live's tests: the server core with a real WebSocket client on
# loopback (live_test), and qcar-live beside real runs (live_run_test: a port
# in use, bad options, a stalled client against a lockstep run's bit-for-bit
# result and a real-time run's deadline misses).
include(GoogleTest)
add_executable(live_test live_test.cpp)
target_link_libraries(live_test PRIVATE qcar::live nlohmann_json::nlohmann_json GTest::gtest_main)
gtest_discover_tests(live_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60)
