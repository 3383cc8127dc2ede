# qcar::recorder - the measured-data CSV format and the MCAP writer/reader.
# No DDS here: the DDS processes (recorder/app) link this library.
add_library(qcar_recorder
  src/atomic_file.cpp
  src/measured_csv.cpp
  src/mcap_records.cpp
  src/mcap_writer.cpp
  src/mcap_reader.cpp
  src/mcap_recover.cpp
  src/cdr.cpp
  src/tools.cpp
  src/record_report.cpp)
add_library(qcar::recorder ALIAS qcar_recorder)
target_include_directories(qcar_recorder PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(qcar_recorder PRIVATE fmt::fmt PkgConfig::ZSTD nlohmann_json::nlohmann_json qcar::report)
set_target_properties(qcar_recorder PROPERTIES POSITION_INDEPENDENT_CODE ON)

# `qcar record ...` (CLI11 only here, so the core library stays lean).
add_library(qcar_recorder_cli src/cli.cpp)
add_library(qcar::recorder_cli ALIAS qcar_recorder_cli)
target_link_libraries(qcar_recorder_cli PUBLIC qcar::recorder PRIVATE CLI11::CLI11)

if(BUILD_TESTING)
  add_executable(recorder_test
    test/measured_csv_test.cpp
    test/mcap_test.cpp
    test/cdr_test.cpp
    test/tools_test.cpp)
  # Fast CDR (serialization only, no DDS) is the reference encoder of the decoder tests.
  target_link_libraries(recorder_test PRIVATE qcar::test_support qcar::recorder qcar::recorder_cli CLI11::CLI11 fastcdr
                        nlohmann_json::nlohmann_json GTest::gtest_main)
  target_compile_definitions(recorder_test PRIVATE QCAR_IDL_FILE="${PROJECT_SOURCE_DIR}/idl/qcar.idl")
  include(GoogleTest)
  gtest_discover_tests(recorder_test)
endif()

# qcar-recorder (DDS): only this subfolder links Fast DDS.
add_subdirectory(app)

# Writer/reader throughput (Google Benchmark); not a test.
add_executable(recorder_bench bench/mcap_bench.cpp)
target_link_libraries(recorder_bench PRIVATE qcar::recorder benchmark::benchmark)

# libFuzzer harness for the MCAP reader (recorder/fuzz), run for a bounded
# time as the test mcap_fuzz: built here when the compiler is clang, and by
# clang in a build of its own (fuzz/run_fuzz.cmake) when it is GCC, the
# default, so that CI runs it either way. build.sh installs clang.
if(BUILD_TESTING)
  add_executable(mcap_fuzz_seed fuzz/mcap_fuzz_seed.cpp)
  target_link_libraries(mcap_fuzz_seed PRIVATE qcar::recorder)
  set(QCAR_FUZZ_CORPUS "${CMAKE_CURRENT_BINARY_DIR}/mcap_fuzz_corpus")
  set(QCAR_FUZZ_SECONDS 20 CACHE STRING "Bounded run time of the MCAP fuzz test [s]")
  add_test(NAME mcap_fuzz_seed COMMAND ${CMAKE_COMMAND} -E make_directory ${QCAR_FUZZ_CORPUS})
  add_test(NAME mcap_fuzz_seed_files COMMAND mcap_fuzz_seed ${QCAR_FUZZ_CORPUS})
  set_tests_properties(mcap_fuzz_seed PROPERTIES FIXTURES_SETUP mcap_corpus_dir)
  set_tests_properties(mcap_fuzz_seed_files PROPERTIES FIXTURES_REQUIRED mcap_corpus_dir
                                                       FIXTURES_SETUP mcap_corpus)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    add_subdirectory(fuzz)
    add_test(NAME mcap_fuzz
             COMMAND mcap_fuzz ${QCAR_FUZZ_CORPUS} -max_total_time=${QCAR_FUZZ_SECONDS} -rss_limit_mb=1024
                     -timeout=10 -print_final_stats=1)
  else()
    find_program(QCAR_CLANGXX NAMES clang++ clang++-14)
    if(NOT QCAR_CLANGXX)
      message(FATAL_ERROR "clang++ not found: the MCAP reader's fuzz test needs it (./build.sh installs clang)")
    endif()
    add_test(NAME mcap_fuzz
             COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/fuzz
                     -DBINARY_DIR=${CMAKE_CURRENT_BINARY_DIR}/fuzz-clang -DCXX=${QCAR_CLANGXX}
                     -DCORPUS=${QCAR_FUZZ_CORPUS} -DSECONDS=${QCAR_FUZZ_SECONDS}
                     -P ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/run_fuzz.cmake
             WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  endif()
  set_tests_properties(mcap_fuzz PROPERTIES FIXTURES_REQUIRED mcap_corpus TIMEOUT 600 LABELS fuzz)
endif()
add_subdirectory(interop)
