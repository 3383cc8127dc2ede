# qcar::config - the parameter set (symbol table) and its TOML loader.
# The reference file is compiled in, so binaries work without ../shared.
set(QCAR_REFERENCE_TOML "${CMAKE_CURRENT_SOURCE_DIR}/rig-parameters.toml")
set(QCAR_REFERENCE_CPP "${CMAKE_CURRENT_BINARY_DIR}/reference_toml.cpp")
add_custom_command(
  OUTPUT "${QCAR_REFERENCE_CPP}"
  COMMAND ${CMAKE_COMMAND} -DIN=${QCAR_REFERENCE_TOML} -DOUT=${QCAR_REFERENCE_CPP}
          -P "${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake"
  DEPENDS "${QCAR_REFERENCE_TOML}" "${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake"
  COMMENT "Embedding config/rig-parameters.toml")

# qcar's version and the commit the build was configured from (provenance).
execute_process(COMMAND git rev-parse --short=12 HEAD
                WORKING_DIRECTORY "${PROJECT_SOURCE_DIR}"
                OUTPUT_VARIABLE QCAR_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE
                RESULT_VARIABLE qcar_git_rc ERROR_QUIET)
if(NOT qcar_git_rc EQUAL 0 OR QCAR_GIT_COMMIT STREQUAL "")
  set(QCAR_GIT_COMMIT "unknown")
endif()
configure_file(src/version.cpp.in "${CMAKE_CURRENT_BINARY_DIR}/version.cpp" @ONLY)

add_library(qcar_config
  src/load.cpp
  src/write.cpp
  src/provenance.cpp
  "${CMAKE_CURRENT_BINARY_DIR}/version.cpp"
  "${QCAR_REFERENCE_CPP}")
add_library(qcar::config ALIAS qcar_config)
target_include_directories(qcar_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_config PRIVATE toml11::toml11 fmt::fmt)
set_target_properties(qcar_config PROPERTIES POSITION_INDEPENDENT_CODE ON)

configure_file(rig-parameters.toml "${QCAR_DATA_DIR}/rig-parameters.toml" COPYONLY)

if(BUILD_TESTING)
  add_executable(config_test test/config_test.cpp test/provenance_test.cpp)
  target_link_libraries(config_test PRIVATE qcar::config GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(config_test)
endif()
