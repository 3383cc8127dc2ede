# qcar::plant - the 1/4-car rig (passive and active), body-bearing friction,
# CVODE / ARKODE integration, and the linearised models of eqs. 7-8 and 35.
add_library(qcar_plant
  src/linear_model.cpp
  src/rig_model.cpp
  src/integrator.cpp
  src/rig.cpp)
add_library(qcar::plant ALIAS qcar_plant)
target_include_directories(qcar_plant PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_plant
  PUBLIC qcar::config Eigen3::Eigen
  PRIVATE SUNDIALS::cvode_shared SUNDIALS::arkode_shared SUNDIALS::nvecserial_shared SUNDIALS::sunmatrixdense_shared
          SUNDIALS::sunlinsoldense_shared fmt::fmt)
set_target_properties(qcar_plant PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(BUILD_TESTING)
  add_executable(plant_test
    test/linear_model_test.cpp
    test/rig_test.cpp)
  target_link_libraries(plant_test PRIVATE qcar::plant GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(plant_test)
endif()

