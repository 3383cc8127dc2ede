# qcar::hosts - test hosts: network namespaces on a bridge, faults (iptables
# in a namespace, link down/up), teardown on every exit path. No DDS, no
# physics (see include/qcar/hosts/hosts.h, docs/hosts.md). Needs root.
add_library(qcar_hosts src/hosts.cpp)
add_library(qcar::hosts ALIAS qcar_hosts)
target_include_directories(qcar_hosts PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_hosts PRIVATE fmt::fmt)
find_package(Threads REQUIRED)
target_link_libraries(qcar_hosts PUBLIC Threads::Threads)

# `qcar hosts up|down|list` (CLI11 only here).
add_library(qcar_hosts_cli src/cli.cpp)
add_library(qcar::hosts_cli ALIAS qcar_hosts_cli)
target_link_libraries(qcar_hosts_cli PUBLIC qcar::hosts PRIVATE CLI11::CLI11 fmt::fmt)

if(BUILD_TESTING)
  add_executable(hosts_test test/hosts_test.cpp)
  target_link_libraries(hosts_test PRIVATE qcar::hosts fmt::fmt GTest::gtest_main)
  include(GoogleTest)
  # As root (namespaces); no test skips: one that cannot make hosts fails and says why.
  gtest_discover_tests(hosts_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 60 LABELS netns)
endif()
