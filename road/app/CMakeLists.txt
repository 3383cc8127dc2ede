# qcar-road: a road source as a DDS process (thin main + the DDS adapter).
add_library(qcar_road_node STATIC road_node.cpp)
target_include_directories(qcar_road_node PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(qcar_road_node PUBLIC qcar::road qcar::idl)

add_executable(qcar-road main.cpp)
target_link_libraries(qcar-road PRIVATE qcar_road_node qcar::config qcar::node)
set_target_properties(qcar-road PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
