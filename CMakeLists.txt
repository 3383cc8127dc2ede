cmake_minimum_required(VERSION 3.25)
project(qcar VERSION 0.1.0 LANGUAGES C CXX)

# qcar: 1/4-car active-suspension rig simulation and DDS co-simulation.
# One library per top-level folder; see docs/architecture.md for the graph.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

include(CTest)

# A compiler cache where the machine has one: rebuilds of a fresh clone and of
# other checkouts (worktrees) of the same sources reuse earlier objects.
find_program(QCAR_CCACHE ccache)
if(QCAR_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  # Paths below the source tree are hashed relative to it, so a clone in
  # another folder hits the same cache entries.
  set(_qcar_launcher env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR} CCACHE_NOHASHDIR=1 ${QCAR_CCACHE})
  set(CMAKE_C_COMPILER_LAUNCHER ${_qcar_launcher})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${_qcar_launcher})
endif()

# Every dependency comes from Debian 12's packages (see build.sh).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(SUNDIALS 6 REQUIRED)
find_package(toml11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(Ceres REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_program(FASTDDSGEN fastddsgen REQUIRED)

add_compile_options(-Wall -Wextra -Wpedantic)

# Where binaries look for shipped data (parameter file, QoS profiles).
set(QCAR_DATA_DIR "${CMAKE_BINARY_DIR}/share/qcar")
file(MAKE_DIRECTORY "${QCAR_DATA_DIR}")

# Every executable the tree builds: all are installed (cmake/install.cmake)
# and tests/install_test.cpp checks the installed tree against this list.
set(QCAR_EXECUTABLES qcar qcar-plant qcar-bridge qcar-rig-emulator qcar-road qcar-controller qcar-recorder qcar-replay qcar-live)

# The helpers every test folder shares (tests/include/qcar/test): binaries
# under test, temporary directories, files, argument lists, bounded waits,
# bit-for-bit comparison with qcar simulate. Header-only; linked by tests.
if(BUILD_TESTING)
  add_library(qcar_test_support INTERFACE)
  add_library(qcar::test_support ALIAS qcar_test_support)
  target_include_directories(qcar_test_support INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/tests/include)
  target_link_libraries(qcar_test_support INTERFACE qcar::idl GTest::gtest)
  target_compile_definitions(qcar_test_support INTERFACE QCAR_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
                                                         QCAR_PROFILES_FILE="${QCAR_DATA_DIR}/qcar_profiles.xml")
endif()

add_subdirectory(config)
add_subdirectory(cli)
add_subdirectory(plant)
add_subdirectory(road)
add_subdirectory(controller)
add_subdirectory(recorder)
add_subdirectory(loop)
add_subdirectory(report)
add_subdirectory(idl)
add_subdirectory(bridge)
add_subdirectory(convert)
add_subdirectory(rig)
add_subdirectory(security)
add_subdirectory(hosts)
add_subdirectory(diagnose)
add_subdirectory(live)
add_subdirectory(sim)
add_subdirectory(campaign)
add_subdirectory(app)
add_subdirectory(bench)
if(BUILD_TESTING)
  add_subdirectory(tests)
  # Tests that make network namespaces, mount namespaces or raw sockets
  # (labels netns and install) need root; as root (CI) they run and never skip.
  execute_process(COMMAND id -u OUTPUT_VARIABLE _qcar_uid OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT _qcar_uid STREQUAL "0")
    message(WARNING "qcar: not root (uid ${_qcar_uid}): the tests labelled 'netns' (network namespaces, iptables, "
                    "AF_PACKET) and 'install' (a mount namespace hides the build tree) need root and will fail; "
                    "so do the tests labelled 'realtime' (SCHED_FIFO, mlockall); "
                    "run the tests as root, or leave them out: ctest --preset release -LE 'netns|install|realtime'")
  endif()
endif()

# cmake --install, find_package(qcar), cpack -G DEB (cmake/install.cmake).
include(cmake/install.cmake)
