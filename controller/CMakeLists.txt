# The control-law SDK (header only, installed): the C ABI of plugins.
include(sdk/sdk.cmake)

# qcar::controller - control laws (pure functions of the sensors) and the
# pole-assignment design of the paper's appendix (eqs. 40-54).
add_library(qcar_controller
  src/pole_assignment.cpp
  src/law.cpp
  src/frequency_response.cpp
  src/provenance.cpp
  src/law_setup.cpp
  src/lqr.cpp
  src/hook_laws.cpp
  src/plugin_law.cpp)
add_library(qcar::controller ALIAS qcar_controller)
target_include_directories(qcar_controller PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_controller
  PUBLIC qcar::config qcar::plant qcar::sdk Eigen3::Eigen
  PRIVATE fmt::fmt toml11::toml11 ${CMAKE_DL_LIBS})
set_target_properties(qcar_controller PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The example plugin (examples/controller-plugin/), built in-tree too.
qcar_add_law_plugin(qcar_law_hook ${PROJECT_SOURCE_DIR}/examples/controller-plugin/hook_law.cpp)

if(BUILD_TESTING)
  add_executable(controller_test
    test/pole_assignment_test.cpp
    test/law_test.cpp
    test/frequency_response_test.cpp
    test/laws_test.cpp
    test/plugin_law_test.cpp)
  target_link_libraries(controller_test PRIVATE qcar::controller qcar::plant qcar::config GTest::gtest_main)
  # Plugins the loader must refuse or police (test/plugins/).
  foreach(p bad_abi no_entry nan_law)
    add_library(qcar_test_law_${p} MODULE test/plugins/${p}.cpp)
    target_link_libraries(qcar_test_law_${p} PRIVATE qcar::sdk)
    set_target_properties(qcar_test_law_${p} PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY "${CMAKE_CURRENT_BINARY_DIR}/test_plugins")
    add_dependencies(controller_test qcar_test_law_${p})
  endforeach()
  add_dependencies(controller_test qcar_law_hook)
  target_compile_definitions(controller_test PRIVATE
    QCAR_TEST_PLUGIN_DIR="${CMAKE_CURRENT_BINARY_DIR}/test_plugins"
    QCAR_LAW_DIR="${QCAR_LAW_DIR}")
  include(GoogleTest)
  gtest_discover_tests(controller_test)
endif()

# DDS process (owned by the dds helper): qcar-controller
add_subdirectory(app)
