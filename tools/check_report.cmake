# A report page (--report DIR, tools/report.hpp) written by a tool on the bundled scenes, then checked by
# tools/check_report.py: it parses (xmllint --html), every link and picture it names is in DIR, and
# headless Chromium renders it without an error and not blank (without Chromium the test is skipped).
# Run with cmake -DEXE=<tool> "-DARGS=<its arguments>" -DDIR=<scratch> -DPYTHON=<python3>
#   -DCHECK=<check_report.py> [-DFILES=<files the folder must hold, relative>]
#   [-DPICTURES=<a glob, relative> -DMIN_PICTURES=<how many it must match at least>] -P check_report.cmake.
foreach(v EXE DIR PYTHON CHECK)
  if(NOT DEFINED ${v})
    message(FATAL_ERROR "check_report: ${v} is not set")
  endif()
endforeach()
file(REMOVE_RECURSE ${DIR})
execute_process(COMMAND ${EXE} ${ARGS} --quiet --report ${DIR} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "report written to [^\n]* in ([0-9.]+) s \\(the run took ([0-9.]+) s\\)")
  message(FATAL_ERROR "check_report: ${EXE} exited ${rc} without writing the report:\n${out}\n${err}")
endif()
message(STATUS "report written in ${CMAKE_MATCH_1} s after a run of ${CMAKE_MATCH_2} s")
foreach(f IN LISTS FILES)
  if(NOT EXISTS ${DIR}/${f})
    message(FATAL_ERROR "check_report: the report has no ${f}")
  endif()
endforeach()
if(DEFINED PICTURES)
  file(GLOB pictures ${DIR}/${PICTURES})
  list(LENGTH pictures n)
  if(n LESS MIN_PICTURES)
    message(FATAL_ERROR "check_report: ${n} files match ${PICTURES}, want at least ${MIN_PICTURES}")
  endif()
endif()
execute_process(COMMAND ${PYTHON} ${CHECK} ${DIR} --screenshot ${DIR}/screenshot.png RESULT_VARIABLE rc)
if(rc EQUAL 77)
  message("check_report: SKIP (no headless Chromium: Debian's chromium-headless-shell)")  # SKIP_REGULAR_EXPRESSION
  return()
endif()
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "check_report: ${CHECK} ${DIR} failed (exit code ${rc})")
endif()
