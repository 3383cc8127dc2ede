# qcar::live - the live view of a running rig (docs/live.md): the Foxglove
# WebSocket protocol server core (Boost.Beast, header-only, Debian's
# libboost1.81-dev), per-client bounded send queues, the DDS source
# (best-effort readers, CDR re-serialized with the generated types) and the
# live page; qcar-live is its thin main.
find_package(Boost 1.81 REQUIRED CONFIG COMPONENTS headers)
find_package(Threads REQUIRED)

# Embedded at configure time (re-run when either file changes).
file(READ "${PROJECT_SOURCE_DIR}/idl/qcar.idl" QCAR_IDL_TEXT)
configure_file(src/idl_text.cpp.in "${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp" @ONLY)
file(READ "${CMAKE_CURRENT_SOURCE_DIR}/page/live.html" QCAR_LIVE_PAGE)
configure_file(src/page.cpp.in "${CMAKE_CURRENT_BINARY_DIR}/page.cpp" @ONLY)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             "${PROJECT_SOURCE_DIR}/idl/qcar.idl" "${CMAKE_CURRENT_SOURCE_DIR}/page/live.html")

add_library(qcar_live
  src/send_queue.cpp
  src/protocol.cpp
  src/server.cpp
  src/dds_source.cpp
  "${CMAKE_CURRENT_BINARY_DIR}/idl_text.cpp"
  "${CMAKE_CURRENT_BINARY_DIR}/page.cpp")
add_library(qcar::live ALIAS qcar_live)
target_include_directories(qcar_live PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_live PUBLIC qcar::idl Boost::headers Threads::Threads
                      PRIVATE nlohmann_json::nlohmann_json fmt::fmt)

add_executable(qcar-live app/main.cpp)
target_link_libraries(qcar-live PRIVATE qcar::live qcar::node nlohmann_json::nlohmann_json fmt::fmt)
set_target_properties(qcar-live PROPERTIES RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")

if(BUILD_TESTING)
  add_subdirectory(test)
endif()
if(BUILD_TESTING)
  add_subdirectory(interop)
endif()

# The message rate the server core sustains to one client (not a test: prints figures).
add_executable(live_bench bench/live_bench.cpp)
target_link_libraries(live_bench PRIVATE qcar::live)
