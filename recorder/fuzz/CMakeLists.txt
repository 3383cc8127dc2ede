# libFuzzer harness for the MCAP reader (clang only: -fsanitize=fuzzer).
# The reader's sources are compiled into the harness so the fuzzer sees
# their coverage. Used two ways:
#   - add_subdirectory(fuzz) from recorder/ when the build's compiler is clang;
#   - as a project of its own, configured with clang by run_fuzz.cmake when
#     the build's compiler is GCC (the default), so the harness still runs.
cmake_minimum_required(VERSION 3.25)
if(NOT DEFINED PROJECT_NAME)
  project(qcar_mcap_fuzz CXX)
  set(CMAKE_CXX_STANDARD 20)
  set(CMAKE_CXX_STANDARD_REQUIRED ON)
  find_package(fmt REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
endif()
set(_r "${CMAKE_CURRENT_SOURCE_DIR}/..")
add_executable(mcap_fuzz
  mcap_fuzz.cpp
  ${_r}/src/cdr.cpp
  ${_r}/src/mcap_records.cpp
  ${_r}/src/mcap_writer.cpp
  ${_r}/src/mcap_reader.cpp)
target_include_directories(mcap_fuzz PRIVATE ${_r}/include)
target_compile_options(mcap_fuzz PRIVATE -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1)
target_link_options(mcap_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
target_link_libraries(mcap_fuzz PRIVATE fmt::fmt PkgConfig::ZSTD)
