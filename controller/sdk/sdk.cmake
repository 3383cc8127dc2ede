# qcar::sdk - the control-law SDK: header only (qcar/sdk/law.h, the C ABI;
# law.hpp, the C++ helper; hook.hpp, skyhook/groundhook equations). Installed
# with the qcar CMake package (cmake/install.cmake); plugins link only this.
add_library(qcar_sdk INTERFACE)
add_library(qcar::sdk ALIAS qcar_sdk)
target_include_directories(qcar_sdk INTERFACE
  $<BUILD_INTERFACE:${CMAKE_CURRENT_LIST_DIR}/include>
  $<INSTALL_INTERFACE:include>)
target_compile_features(qcar_sdk INTERFACE cxx_std_20)
set_target_properties(qcar_sdk PROPERTIES EXPORT_NAME sdk)

# Plugins qcar ships (built from examples/controller-plugin/, the very
# sources the out-of-tree example builds) go where the loader looks for a
# bare file name: <bin>/../lib/qcar/laws/.
set(QCAR_LAW_DIR "${CMAKE_BINARY_DIR}/lib/qcar/laws" CACHE INTERNAL "where the build tree puts law plugins")
function(qcar_add_law_plugin target)
  add_library(${target} MODULE ${ARGN})
  target_link_libraries(${target} PRIVATE qcar::sdk)
  set_target_properties(${target} PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY "${QCAR_LAW_DIR}"
                                             CXX_VISIBILITY_PRESET hidden)
endfunction()
