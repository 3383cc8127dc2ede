# qcar-controller: a control law as a DDS process (thin main + the DDS adapter).
add_library(qcar_controller_node STATIC controller_node.cpp)
target_include_directories(qcar_controller_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qcar_controller_node PUBLIC qcar::controller qcar::idl PRIVATE qcar::convert)

add_executable(qcar-controller main.cpp)
target_link_libraries(qcar-controller PRIVATE qcar_controller_node qcar::config qcar::node qcar::security)
set_target_properties(qcar-controller PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
