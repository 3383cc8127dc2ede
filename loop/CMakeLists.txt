# qcar::loop - the control period in one place: the period state machine,
# the arbitration between controllers, the controller port and the rig
# backend (the simulated rig here; the UDP rig link in bridge/). No DDS, no
# threads, no clock of its own: qcar simulate, qcar-plant, qcar-bridge and
# the benchmarks all drive it.
add_library(qcar_loop
  src/loop.cpp
  src/signals.cpp)
add_library(qcar::loop ALIAS qcar_loop)
target_include_directories(qcar_loop PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_loop
  PUBLIC qcar::plant qcar::road qcar::recorder
  PRIVATE fmt::fmt)

if(BUILD_TESTING)
  add_executable(loop_test test/loop_test.cpp)
  target_link_libraries(loop_test PRIVATE qcar::loop qcar::controller qcar::config GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(loop_test)
  # Every heap allocation of the process counted over 10,000 periods (malloc
  # and friends interposed in this executable only).
  add_executable(loop_alloc_test test/alloc_test.cpp)
  target_link_libraries(loop_alloc_test PRIVATE qcar::loop qcar::controller qcar::config GTest::gtest_main)
  gtest_discover_tests(loop_alloc_test)
endif()
