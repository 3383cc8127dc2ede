# The rig node: one rig as a DDS participant (rig_node.*), driving qcar::loop
# with a backend - the simulated rig in qcar-plant, the UDP rig link in
# qcar-bridge (bridge/app). Thin mains around it.
add_library(qcar_rig_node STATIC rig_node.cpp)
target_include_directories(qcar_rig_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qcar_rig_node
  PUBLIC qcar::loop qcar::idl
  PRIVATE qcar::recorder fmt::fmt nlohmann_json::nlohmann_json)

add_executable(qcar-plant main.cpp)
target_link_libraries(qcar-plant PRIVATE qcar_rig_node qcar::plant qcar::config CLI11::CLI11)
set_target_properties(qcar-plant PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
