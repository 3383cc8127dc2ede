# qcar-rig-emulator: the simulated rig behind the rig link's rig side - the
# rig link's master clock, driving qcar::loop like every other rig.
add_executable(qcar-rig-emulator emulator_main.cpp)
target_link_libraries(qcar-rig-emulator PRIVATE qcar::bridge qcar::convert qcar::loop qcar::plant qcar::config qcar::cli qcar::node CLI11::CLI11
                                                fmt::fmt nlohmann_json::nlohmann_json)
set_target_properties(qcar-rig-emulator PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
