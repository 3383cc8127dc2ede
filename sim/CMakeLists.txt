# qcar::sim - closed-loop and open-loop runs in one process (through
# qcar::loop), the paper's comparisons, ISO 2631-1 comfort figures and the
# comparison of control laws. No DDS, no command line (app/ has the `qcar`
# command).
add_library(qcar_sim
  src/closed_loop.cpp
  src/open_loop.cpp
  src/paper.cpp
  src/iso2631.cpp
  src/compare_laws.cpp)
add_library(qcar::sim ALIAS qcar_sim)
target_include_directories(qcar_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_sim
  PUBLIC qcar::config qcar::plant qcar::road qcar::controller qcar::recorder qcar::loop nlohmann_json::nlohmann_json
  PRIVATE fmt::fmt Eigen3::Eigen)

if(BUILD_TESTING)
  add_executable(sim_test test/sim_test.cpp test/compare_laws_test.cpp)
  target_link_libraries(sim_test PRIVATE qcar::sim GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(sim_test DISCOVERY_TIMEOUT 60)
endif()
