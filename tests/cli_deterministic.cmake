# Determinism across processes: the same command twice writes byte-identical CSV.
# Catches anything that depends on addresses, uninitialised memory, threads or a clock.
foreach(run a b)
  execute_process(COMMAND ${CLI} demo --out ${WORK_DIR}/deterministic_${run}.csv
                  RESULT_VARIABLE result OUTPUT_QUIET ERROR_QUIET)
  if(NOT result EQUAL 0)
    message(FATAL_ERROR "retarget demo failed (${result})")
  endif()
endforeach()
execute_process(COMMAND ${CMAKE_COMMAND} -E compare_files
                ${WORK_DIR}/deterministic_a.csv ${WORK_DIR}/deterministic_b.csv
                RESULT_VARIABLE different)
if(different)
  message(FATAL_ERROR "two runs of the same command wrote different joint trajectories")
endif()
file(SIZE ${WORK_DIR}/deterministic_a.csv bytes)
message(STATUS "two runs, ${bytes} bytes each, identical")
