# qcar::report - the one plotting module (inline SVG written in C++) and the
# HTML page builder, shared by the paper, run and diagnosis reports.
# No physics, no DDS: fmt only.
add_library(qcar_report
  src/plot.cpp
  src/page.cpp
  src/run_page.cpp)
add_library(qcar::report ALIAS qcar_report)
target_include_directories(qcar_report PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_report PRIVATE fmt::fmt)
set_target_properties(qcar_report PROPERTIES POSITION_INDEPENDENT_CODE ON)

if(BUILD_TESTING)
  add_executable(report_test test/report_test.cpp)
  target_link_libraries(report_test PRIVATE qcar::report GTest::gtest_main)
  include(GoogleTest)
  gtest_discover_tests(report_test PROPERTIES LABELS report)
endif()

# The pages end to end: qcar paper --report, qcar run --out DIR
# (a lockstep failover over DDS) and qcar record report, rendered by headless
# Chromium. Real processes on a private domain: run alone (RUN_SERIAL).
if(BUILD_TESTING)
  add_executable(report_pages_test test/pages_test.cpp)
  target_link_libraries(report_pages_test PRIVATE qcar::idl qcar::recorder GTest::gtest_main)
  target_compile_definitions(report_pages_test PRIVATE
    QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
    QCAR_PROFILES_FILE="${QCAR_DATA_DIR}/qcar_profiles.xml")
  add_dependencies(report_pages_test qcar qcar-plant qcar-road qcar-controller qcar-recorder)
  gtest_discover_tests(report_pages_test DISCOVERY_TIMEOUT 60
                       PROPERTIES LABELS report TIMEOUT 400 RUN_SERIAL TRUE)
endif()
