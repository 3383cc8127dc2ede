# qcar::controller - control laws (pure functions of the sensors) and the
# pole-assignment design of the paper's appendix (eqs. 40-54).
add_library(qcar_controller
  src/pole_assignment.cpp
  src/law.cpp
  src/frequency_response.cpp
  src/provenance.cpp)
add_library(qcar::controller ALIAS qcar_controller)
target_include_directories(qcar_controller PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_controller
  PUBLIC qcar::config qcar::plant Eigen3::Eigen
  PRIVATE fmt::fmt)
set_target_properties(qcar_controller PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(BUILD_TESTING)
  add_executable(controller_test
    test/pole_assignment_test.cpp
    test/law_test.cpp
    test/frequency_response_test.cpp)
  target_link_libraries(controller_test PRIVATE qcar::controller qcar::plant qcar::config GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(controller_test)
endif()

# DDS process (owned by the dds helper): qcar-controller
add_subdirectory(app)
