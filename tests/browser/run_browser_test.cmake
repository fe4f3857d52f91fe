# report.browser: retargets a motion with --report, then drives the page in headless Chromium
# (check_report.mjs). -DCLI -DNODE -DBROWSER_DIR (the folder whose node_modules holds
# playwright-core; the script is copied there, as ES modules resolve from their own folder)
# -DWORK_DIR -DNAME, the run's arguments as -DRUN_ARGS (a ;-list), optional -DMAX_BYTES.
set(prefix ${WORK_DIR}/${NAME})
execute_process(COMMAND ${CLI} ${RUN_ARGS} --out ${prefix}.csv --report ${prefix}.html
                OUTPUT_FILE ${prefix}.stdout RESULT_VARIABLE result)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "retarget failed (${result})")
endif()
file(SIZE ${prefix}.html bytes)
message(STATUS "${prefix}.html: ${bytes} bytes")
if(DEFINED MAX_BYTES AND bytes GREATER MAX_BYTES)
  message(FATAL_ERROR "the report is ${bytes} bytes, over ${MAX_BYTES}")
endif()
file(COPY ${CMAKE_CURRENT_LIST_DIR}/check_report.mjs DESTINATION ${BROWSER_DIR})
execute_process(COMMAND ${NODE} ${BROWSER_DIR}/check_report.mjs ${prefix}.html ${prefix}.csv
                ${prefix}.stdout ${WORK_DIR}/screenshots/${NAME}
                RESULT_VARIABLE result)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "the browser checks failed")
endif()
