# ctest check of a tool's command line (run with cmake -P):
#   -DEXE=<tool> -DNAME=<its name> [-DGOOD=<a readable CommonRoad file> -DOUT=<scratch dir> [-DEXTRA=<args;...>]]
# --help prints the usage on stdout and exits 0; an unknown option is one line on stderr and exit code 2.
# With GOOD: a broken file beside it is reported in one line (the file and the reason), the good one is
# still processed, and the exit code is 1 with a count of the skipped files; --strict stops at the broken
# file. Without GOOD (a tool of one file): the broken file is one line and exit code 1.
execute_process(COMMAND ${EXE} --help RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "usage: ${NAME}")
  message(FATAL_ERROR "${NAME} --help (${rc}):\n${out}\n${err}")
endif()
execute_process(COMMAND ${EXE} --frobnicate RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "^${NAME}: unknown option --frobnicate\n")
  message(FATAL_ERROR "${NAME} --frobnicate (${rc}):\n${out}\n${err}")
endif()
file(MAKE_DIRECTORY ${OUT})
set(broken ${OUT}/USA_Broken-1_1_T-1.xml)
file(WRITE ${broken} "<commonRoad><lanelet id=\"1\"><leftBound>")
if(GOOD)
  execute_process(COMMAND ${EXE} ${GOOD} ${broken} ${EXTRA} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 1 OR NOT err MATCHES "skipping [^\n]*USA_Broken-1_1_T-1.xml: [^\n]*not well-formed XML"
     OR NOT err MATCHES "1 of 2 files could not be read and were skipped")
    message(FATAL_ERROR "${NAME} with a broken file (${rc}):\n${out}\n${err}")
  endif()
  execute_process(COMMAND ${EXE} ${broken} ${GOOD} ${EXTRA} --strict RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 1 OR NOT err MATCHES "USA_Broken-1_1_T-1.xml: not well-formed XML[^\n]*--strict: stopping")
    message(FATAL_ERROR "${NAME} --strict with a broken file (${rc}):\n${out}\n${err}")
  endif()
else()
  execute_process(COMMAND ${EXE} ${broken} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 1 OR NOT err MATCHES "^${NAME}: [^\n]*USA_Broken-1_1_T-1.xml: not well-formed XML[^\n]*\n$")
    message(FATAL_ERROR "${NAME} with a broken file (${rc}):\n${out}\n${err}")
  endif()
endif()
