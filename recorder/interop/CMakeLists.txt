# Interoperability of qcar's MCAP files with the field's own readers: the npm
# packages @mcap/core and @foxglove/omgidl-serialization (versions pinned by
# the committed package-lock.json) read files written by qcar::recorder.
#
# Needs node (>= 18) and npm at configure time; without them the tests are
# simply not registered (see README.md). The npm packages are installed by
# the CTest fixture `mcap_interop_npm_ci` (`npm ci` into the build tree).
find_program(QCAR_NODE node)
find_program(QCAR_NPM npm)
if(NOT BUILD_TESTING)
  return()
endif()
if(NOT QCAR_NODE OR NOT QCAR_NPM)
  message(STATUS "recorder/interop: node or npm not found - the MCAP interop test (npm readers) is not registered")
  return()
endif()

# The script runs beside its node_modules in the build tree (ESM resolves
# packages from the script's own folder); the source tree stays clean.
set(QCAR_INTEROP_NPM_DIR "${CMAKE_CURRENT_BINARY_DIR}/npm")
foreach(f package.json package-lock.json read_mcap.mjs)
  configure_file(${f} "${QCAR_INTEROP_NPM_DIR}/${f}" COPYONLY)
endforeach()

add_executable(mcap_interop_test interop_test.cpp)
target_link_libraries(mcap_interop_test PRIVATE qcar::recorder qcar::idl nlohmann_json::nlohmann_json
                      GTest::gtest_main)
target_compile_definitions(mcap_interop_test PRIVATE
  QCAR_NODE="${QCAR_NODE}"
  QCAR_READ_MCAP="${QCAR_INTEROP_NPM_DIR}/read_mcap.mjs"
  QCAR_IDL_FILE="${PROJECT_SOURCE_DIR}/idl/qcar.idl"
  QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
# The real-recording test runs `qcar run --record` (bin/ of this build: qcar starts qcar-recorder).
add_dependencies(mcap_interop_test qcar qcar-plant qcar-road qcar-controller qcar-recorder)

add_test(NAME mcap_interop_npm_ci
         COMMAND ${QCAR_NPM} ci --no-audit --no-fund --loglevel=error
         WORKING_DIRECTORY "${QCAR_INTEROP_NPM_DIR}")
set_tests_properties(mcap_interop_npm_ci PROPERTIES FIXTURES_SETUP mcap_interop_npm TIMEOUT 300)

include(GoogleTest)
gtest_discover_tests(mcap_interop_test DISCOVERY_TIMEOUT 60 TEST_PREFIX "mcap_interop."
                     PROPERTIES FIXTURES_REQUIRED mcap_interop_npm TIMEOUT 150 RUN_SERIAL TRUE)
