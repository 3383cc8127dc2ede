# qcar::security - DDS Security for qcar's processes: the keystore (CAs,
# identities, S/MIME-signed governance and permissions; OpenSSL 3), the
# pre-flight check of an identity, the dds.sec.* participant properties, and
# `qcar keys`. Depends on qcar::idl only for its participant hook.
find_package(OpenSSL 3 REQUIRED)
add_library(qcar_security
  src/keystore.cpp
  src/secure.cpp
  src/cmd_keys.cpp)
add_library(qcar::security ALIAS qcar_security)
target_include_directories(qcar_security PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_security
  PUBLIC qcar::idl CLI11::CLI11
  PRIVATE OpenSSL::Crypto nlohmann_json::nlohmann_json)

if(BUILD_TESTING)
  add_executable(security_test test/keystore_test.cpp)
  target_link_libraries(security_test PRIVATE qcar::security GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(security_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 LABELS security)
endif()

# The secured processes (real binaries, private domains; see dds_security_test.cpp).
if(BUILD_TESTING)
  add_executable(dds_security_test test/dds_security_test.cpp)
  target_link_libraries(dds_security_test PRIVATE qcar::test_support qcar::security qcar::recorder GTest::gtest_main)
  target_compile_definitions(dds_security_test PRIVATE
    QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
    QCAR_PROFILES_FILE="${QCAR_DATA_DIR}/qcar_profiles.xml")
  add_dependencies(dds_security_test qcar qcar-plant qcar-road qcar-controller qcar-recorder)
  # Real-time runs on 2 shared cores: alone, like dds_integration_test.
  gtest_discover_tests(dds_security_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE LABELS security)
endif()

# Eavesdropping across two network namespaces: needs root (ip netns, AF_PACKET).
if(BUILD_TESTING)
  add_executable(eavesdrop_test test/eavesdrop_test.cpp)
  target_link_libraries(eavesdrop_test PRIVATE qcar::test_support qcar::security GTest::gtest_main)
  target_compile_definitions(eavesdrop_test PRIVATE
    QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
    QCAR_PROFILES_FILE="${QCAR_DATA_DIR}/qcar_profiles.xml")
  add_dependencies(eavesdrop_test qcar-plant qcar-road qcar-controller)
  gtest_discover_tests(eavesdrop_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE LABELS "security;netns")
endif()
