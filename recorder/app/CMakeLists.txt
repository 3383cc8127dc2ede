# qcar-recorder and qcar-replay: thin mains + DDS adapters over
# qcar::recorder (MCAP) and qcar::idl (Fast DDS).
file(READ "${PROJECT_SOURCE_DIR}/idl/qcar.idl" QCAR_IDL_TEXT)
configure_file(idl_text.cpp.in "${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp" @ONLY)

add_library(qcar_recorder_node STATIC recorder_node.cpp replay_node.cpp "${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp")
target_include_directories(qcar_recorder_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qcar_recorder_node PUBLIC qcar::recorder qcar::idl PRIVATE fmt::fmt)

add_executable(qcar-recorder recorder_main.cpp)
target_link_libraries(qcar-recorder PRIVATE qcar_recorder_node qcar::node)
set_target_properties(qcar-recorder PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")

add_executable(qcar-replay replay_main.cpp)
target_link_libraries(qcar-replay PRIVATE qcar_recorder_node qcar::node)
set_target_properties(qcar-replay PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")

if(BUILD_TESTING)
  add_executable(recorder_app_test test/recorder_app_test.cpp)
  target_link_libraries(recorder_app_test PRIVATE qcar_recorder_node GTest::gtest_main)
  add_dependencies(recorder_app_test qcar-recorder qcar-replay)
  target_compile_definitions(recorder_app_test PRIVATE
    QCAR_RECORDER_BIN="$<TARGET_FILE:qcar-recorder>"
    QCAR_REPLAY_BIN="$<TARGET_FILE:qcar-replay>"
    QCAR_PROFILES_FILE="${PROJECT_SOURCE_DIR}/idl/qcar_profiles.xml")
  include(GoogleTest)
  gtest_discover_tests(recorder_app_test DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 120 RUN_SERIAL TRUE)
endif()
