# qcar::recorder - the measured-data CSV format and the MCAP writer/reader.
# No DDS here: the DDS processes (recorder/app) link this library.
add_library(qcar_recorder
  src/atomic_file.cpp
  src/measured_csv.cpp
  src/mcap_records.cpp
  src/mcap_writer.cpp
  src/mcap_reader.cpp
  src/mcap_recover.cpp)
add_library(qcar::recorder ALIAS qcar_recorder)
target_include_directories(qcar_recorder PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_recorder PRIVATE fmt::fmt PkgConfig::ZSTD nlohmann_json::nlohmann_json)
set_target_properties(qcar_recorder PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(BUILD_TESTING)
  add_executable(recorder_test
    test/measured_csv_test.cpp
    test/mcap_test.cpp)
  target_link_libraries(recorder_test PRIVATE qcar::recorder GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(recorder_test)
endif()
