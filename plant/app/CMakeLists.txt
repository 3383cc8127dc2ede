# qcar-plant: the rig as a DDS process (thin main + the DDS adapter).
add_library(qcar_plant_node STATIC plant_node.cpp)
target_include_directories(qcar_plant_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qcar_plant_node
  PUBLIC qcar::plant qcar::idl qcar::sim
  PRIVATE qcar::recorder fmt::fmt nlohmann_json::nlohmann_json)

add_executable(qcar-plant main.cpp)
target_link_libraries(qcar-plant PRIVATE qcar_plant_node qcar::config CLI11::CLI11 qcar::security)
set_target_properties(qcar-plant PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
