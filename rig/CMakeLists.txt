# qcar::rig - the rig's processes. The library is the DDS side of any rig: the rig node (one rig as a DDS
# participant: qcar/road and qcar/command in, qcar/measurement, qcar/state,
# qcar/status, qcar/progress out) driving qcar::loop with a backend, and the
# backend for a rig behind the UDP rig link. qcar-plant (the simulated rig)
# and qcar-bridge (a rig over the rig link) are thin mains around it.
add_library(qcar_rig src/rig_node.cpp src/udp_rig.cpp)
add_library(qcar::rig ALIAS qcar_rig)
target_include_directories(qcar_rig PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_rig
  PUBLIC qcar::loop qcar::idl qcar::node qcar::bridge qcar::config qcar::convert
  PRIVATE qcar::recorder fmt::fmt nlohmann_json::nlohmann_json)

add_executable(qcar-plant app/plant_main.cpp)
target_link_libraries(qcar-plant PRIVATE qcar::rig qcar::plant qcar::security CLI11::CLI11 fmt::fmt)
set_target_properties(qcar-plant PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")

add_executable(qcar-bridge app/bridge_main.cpp)
target_link_libraries(qcar-bridge PRIVATE qcar::rig qcar::security CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
set_target_properties(qcar-bridge PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")

# qcar-rig-emulator: the simulated rig behind the rig side of the rig link
# (the link's master clock), driving qcar::loop like every other rig. No DDS.
add_executable(qcar-rig-emulator app/emulator_main.cpp)
target_link_libraries(qcar-rig-emulator PRIVATE qcar::bridge qcar::convert qcar::loop qcar::plant qcar::config qcar::cli
                                                qcar::node CLI11::CLI11 fmt::fmt nlohmann_json::nlohmann_json)
set_target_properties(qcar-rig-emulator PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
