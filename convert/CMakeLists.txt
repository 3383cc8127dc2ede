# qcar::convert - the one conversion layer between the loop's sample and
# decision, the IDL types and the rig link's frames (and their counters as
# JSON). It knows all three by design; nothing else converts between them.
add_library(qcar_convert src/convert.cpp)
add_library(qcar::convert ALIAS qcar_convert)
target_include_directories(qcar_convert PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_convert PUBLIC qcar::loop qcar::idl qcar::bridge nlohmann_json::nlohmann_json)
set_target_properties(qcar_convert PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(BUILD_TESTING)
  add_executable(convert_test test/convert_test.cpp)
  target_link_libraries(convert_test PRIVATE qcar::convert GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(convert_test)
endif()
