# cmake -DSOURCE_DIR=recorder/fuzz -DBINARY_DIR=... -DCXX=clang++ -DCORPUS=dir
#       -DSECONDS=N -P run_fuzz.cmake
# Builds the MCAP reader's libFuzzer harness with clang in a build of its own
# and runs it on the seed corpus for SECONDS: the test the GCC build runs.
foreach(v SOURCE_DIR BINARY_DIR CXX CORPUS SECONDS)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "run_fuzz.cmake: -D${v}=... is required")
  endif()
endforeach()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${BINARY_DIR} -DCMAKE_CXX_COMPILER=${CXX}
                        -DCMAKE_BUILD_TYPE=RelWithDebInfo
                RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "run_fuzz.cmake: configuring the clang build of the fuzz harness failed (${rc})")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${BINARY_DIR} --target mcap_fuzz -j 2 RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "run_fuzz.cmake: building the fuzz harness with ${CXX} failed (${rc})")
endif()
execute_process(COMMAND ${BINARY_DIR}/mcap_fuzz ${CORPUS} -max_total_time=${SECONDS} -rss_limit_mb=1024
                        -timeout=10 -print_final_stats=1
                RESULT_VARIABLE rc)
if(rc)
  message(FATAL_ERROR "run_fuzz.cmake: the fuzzer found a failing input (exit ${rc}); it wrote it as crash-*/timeout-* in the working directory")
endif()
