# qcar-live against the field's own clients: npm's @foxglove/ws-protocol
# (FoxgloveClient) and @foxglove/omgidl-serialization (versions pinned by the
# committed package-lock.json), and headless Chromium loading the live page.
#
# Needs node (>= 18) and npm at configure time; without them the tests are
# not registered (the Chromium test also needs chromium). The npm packages
# are installed by the CTest fixture `live_interop_npm_ci` (`npm ci` into
# the build tree), like recorder/interop.
find_program(QCAR_NODE node)
find_program(QCAR_NPM npm)
find_program(QCAR_CHROMIUM chromium)
if(NOT QCAR_NODE OR NOT QCAR_NPM)
  message(STATUS "live/interop: node or npm not found - the Foxglove client and live page tests are not registered")
  return()
endif()

# The scripts run beside their node_modules in the build tree (ESM resolves
# packages from the script's own folder); the source tree stays clean.
set(QCAR_LIVE_NPM_DIR "${CMAKE_CURRENT_BINARY_DIR}/npm")
foreach(f package.json package-lock.json live_client.mjs page_check.mjs)
  configure_file(${f} "${QCAR_LIVE_NPM_DIR}/${f}" COPYONLY)
endforeach()

add_executable(live_interop_test live_interop_test.cpp)
target_include_directories(live_interop_test PRIVATE ${PROJECT_SOURCE_DIR}/live/test)
target_link_libraries(live_interop_test PRIVATE qcar::test_support qcar::live qcar::recorder fmt::fmt nlohmann_json::nlohmann_json
                      GTest::gtest_main)
target_compile_definitions(live_interop_test PRIVATE
  QCAR_NODE="${QCAR_NODE}"
  QCAR_CHROMIUM="${QCAR_CHROMIUM}"
  QCAR_LIVE_CLIENT="${QCAR_LIVE_NPM_DIR}/live_client.mjs"
  QCAR_PAGE_CHECK="${QCAR_LIVE_NPM_DIR}/page_check.mjs"
  QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  QCAR_PROFILES_FILE="${QCAR_DATA_DIR}/qcar_profiles.xml")
add_dependencies(live_interop_test qcar-live qcar-plant qcar-road qcar-controller)
if(TARGET qcar)
  add_dependencies(live_interop_test qcar)
endif()

add_test(NAME live_interop_npm_ci
         COMMAND ${QCAR_NPM} ci --no-audit --no-fund --loglevel=error
         WORKING_DIRECTORY "${QCAR_LIVE_NPM_DIR}")
set_tests_properties(live_interop_npm_ci PROPERTIES FIXTURES_SETUP live_interop_npm TIMEOUT 300)

include(GoogleTest)
set(_live_filter "")
if(NOT QCAR_CHROMIUM)
  message(STATUS "live/interop: chromium not found - the live page test is not registered")
  set(_live_filter TEST_FILTER "-*Chromium*")
endif()
gtest_discover_tests(live_interop_test DISCOVERY_TIMEOUT 60 TEST_PREFIX "live_interop." ${_live_filter}
                     PROPERTIES FIXTURES_REQUIRED live_interop_npm TIMEOUT 240 RUN_SERIAL TRUE)
