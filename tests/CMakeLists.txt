# Cross-process integration tests: the real DDS binaries on a private domain
# per test (see dds_integration_test.cpp). Each test has a CTest TIMEOUT.
add_executable(dds_integration_test dds_integration_test.cpp)
target_link_libraries(dds_integration_test PRIVATE qcar::test_support
  qcar::idl qcar::sim qcar::recorder qcar::config nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(dds_integration_test PRIVATE
  QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  QCAR_PROFILES_FILE="${QCAR_DATA_DIR}/qcar_profiles.xml")
# The binaries under test are built before the test.
add_dependencies(dds_integration_test qcar-plant qcar-road qcar-controller qcar-recorder qcar-replay)
if(TARGET qcar)
  add_dependencies(dds_integration_test qcar)
endif()
include(GoogleTest)
# Timing-sensitive (real processes, liveliness leases on 2 shared cores):
# run alone, never beside the CPU-heavy diagnosis tests.
gtest_discover_tests(dds_integration_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)

# The hardware bridge and the rig emulator end to end.
add_executable(bridge_test bridge_test.cpp)
target_link_libraries(bridge_test PRIVATE qcar::test_support
  qcar::idl qcar::sim qcar::bridge qcar::recorder qcar::config nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(bridge_test PRIVATE
  QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  QCAR_PROFILES_FILE="${QCAR_DATA_DIR}/qcar_profiles.xml")
add_dependencies(bridge_test qcar qcar-plant qcar-road qcar-controller qcar-bridge qcar-rig-emulator qcar-recorder)
gtest_discover_tests(bridge_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

# Failover, dead peers and streamed signals with the real processes.
add_executable(failover_test failover_test.cpp)
target_link_libraries(failover_test PRIVATE qcar::test_support
  qcar::idl qcar::sim qcar::recorder qcar::config nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(failover_test PRIVATE
  QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  QCAR_PROFILES_FILE="${QCAR_DATA_DIR}/qcar_profiles.xml")
add_dependencies(failover_test qcar qcar-plant qcar-road qcar-controller)
gtest_discover_tests(failover_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 240 RUN_SERIAL TRUE)

# Recorded runs: real-time recording, exact export, provenance.
add_executable(recorded_runs_test recorded_runs_test.cpp)
target_link_libraries(recorded_runs_test PRIVATE qcar::test_support qcar::idl qcar::recorder nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(recorded_runs_test PRIVATE
  QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  QCAR_PROFILES_FILE="${QCAR_DATA_DIR}/qcar_profiles.xml")
add_dependencies(recorded_runs_test qcar-plant qcar-road qcar-controller qcar-recorder)
if(TARGET qcar)
  add_dependencies(recorded_runs_test qcar)
endif()
gtest_discover_tests(recorded_runs_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)

# Control-law plugins across processes: lockstep equality and a live swap.
add_executable(plugin_integration_test plugin_integration_test.cpp)
target_link_libraries(plugin_integration_test PRIVATE qcar::test_support
  qcar::idl qcar::sim qcar::recorder qcar::config qcar::controller nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(plugin_integration_test PRIVATE
  QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  QCAR_PROFILES_FILE="${QCAR_DATA_DIR}/qcar_profiles.xml"
  QCAR_LAW_DIR="${QCAR_LAW_DIR}")
add_dependencies(plugin_integration_test qcar qcar-plant qcar-road qcar-controller qcar_law_hook)
gtest_discover_tests(plugin_integration_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)

# cmake --install to a temporary prefix, the out-of-tree example plugin built
# against it, run in the installed qcar. Needs every
# installed target built first (the install rules are in cmake/install.cmake).
add_executable(install_test install_test.cpp)
target_link_libraries(install_test PRIVATE qcar::test_support qcar::idl qcar::recorder GTest::gtest_main)
target_compile_definitions(install_test PRIVATE
  QCAR_CMAKE_COMMAND="${CMAKE_COMMAND}" QCAR_BUILD_DIR="${CMAKE_BINARY_DIR}")
add_dependencies(install_test ${QCAR_EXECUTABLES} qcar_law_hook)
string(REPLACE ";" "," _qcar_exe_list "${QCAR_EXECUTABLES}")
target_compile_definitions(install_test PRIVATE QCAR_EXECUTABLES="${_qcar_exe_list}")
gtest_discover_tests(install_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE LABELS install)
# Across hosts: every process in a network namespace of its own,
# faults by iptables in the namespaces. As root; label netns.
add_executable(hosts_dds_test hosts_dds_test.cpp)
target_link_libraries(hosts_dds_test PRIVATE qcar::test_support
  qcar::hosts qcar::idl qcar::sim qcar::recorder qcar::config fmt::fmt nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(hosts_dds_test PRIVATE
  QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  QCAR_PROFILES_FILE="${QCAR_DATA_DIR}/qcar_profiles.xml")
add_dependencies(hosts_dds_test qcar-plant qcar-road qcar-controller qcar-recorder)
if(TARGET qcar)
  add_dependencies(hosts_dds_test qcar)
endif()
# Each host is its own network stack, so these may run beside each other
# (ctest -j2); real time at 1 kHz still wants the cores: RUN_SERIAL for those.
gtest_discover_tests(hosts_dds_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 LABELS netns)

# Real-time set-up of the node skeleton (--rt-priority, --cpus): policy,
# affinity and locked memory of a real process, and the refusals.
add_executable(realtime_test realtime_test.cpp)
target_link_libraries(realtime_test PRIVATE qcar::test_support qcar::idl nlohmann_json::nlohmann_json GTest::gtest_main)
target_compile_definitions(realtime_test PRIVATE
  QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  QCAR_PROFILES_FILE="${QCAR_DATA_DIR}/qcar_profiles.xml")
add_dependencies(realtime_test qcar qcar-road qcar-plant qcar-controller qcar-recorder)
gtest_discover_tests(realtime_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE LABELS realtime)
