# qcar::bridge - the rig link: frames, CRC-32, the UDP link's two
# ends, the rig-side watchdog and a fault-injecting relay. POSIX UDP sockets
# only: no DDS, no physics. Protocol: docs/rig-link.md.
find_package(Threads REQUIRED)
add_library(qcar_bridge
  src/frame.cpp
  src/sequence.cpp
  src/udp.cpp
  src/link.cpp
  src/relay.cpp)
add_library(qcar::bridge ALIAS qcar_bridge)
target_include_directories(qcar_bridge PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_bridge PRIVATE Threads::Threads)
set_target_properties(qcar_bridge PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(BUILD_TESTING)
  include(GoogleTest)
  add_executable(bridge_frame_test test/frame_test.cpp)
  target_link_libraries(bridge_frame_test PRIVATE qcar::bridge GTest::gtest_main)
  gtest_discover_tests(bridge_frame_test PROPERTIES LABELS bridge)

  add_executable(bridge_link_test test/link_test.cpp)
  target_link_libraries(bridge_link_test PRIVATE qcar::bridge GTest::gtest_main Threads::Threads)
  gtest_discover_tests(bridge_link_test PROPERTIES LABELS bridge TIMEOUT 60)
endif()

# Encode/decode and loopback round trip (prints figures; not a test).
add_executable(rig_link_bench bench/rig_link_bench.cpp)
target_link_libraries(rig_link_bench PRIVATE qcar::bridge benchmark::benchmark Threads::Threads)

