# qcar::road - road inputs of the rig (paper section 2): the filtered,
# PI-tracked step/ramp profile and ISO 8608 random roads (eqs. 1-6).
add_library(qcar_road
  src/road_spec.cpp
  src/step_road.cpp
  src/iso_road.cpp
  src/make_road.cpp)
add_library(qcar::road ALIAS qcar_road)
target_include_directories(qcar_road PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_road PUBLIC qcar::config PRIVATE Eigen3::Eigen fmt::fmt)
set_target_properties(qcar_road PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(BUILD_TESTING)
  add_executable(road_test
    test/road_spec_test.cpp
    test/step_road_test.cpp
    test/iso_road_test.cpp)
  target_link_libraries(road_test PRIVATE qcar::road qcar::config Eigen3::Eigen GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(road_test)
endif()

# DDS process (owned by the dds helper): qcar-road
add_subdirectory(app)
