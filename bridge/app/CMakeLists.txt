# qcar-bridge: the rig node (plant/app) with the UDP rig link as its backend;
# qcar-rig-emulator: the plant library in real time as the rig link's master.
add_executable(qcar-bridge bridge_main.cpp udp_rig.cpp)
target_include_directories(qcar-bridge PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qcar-bridge PRIVATE qcar_rig_node qcar::bridge qcar::config CLI11::CLI11 fmt::fmt
                                          nlohmann_json::nlohmann_json)
set_target_properties(qcar-bridge PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")

add_executable(qcar-rig-emulator emulator_main.cpp)
target_link_libraries(qcar-rig-emulator PRIVATE qcar::bridge qcar::loop qcar::plant qcar::config CLI11::CLI11 fmt::fmt
                                                nlohmann_json::nlohmann_json)
set_target_properties(qcar-rig-emulator PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
