# ctest check that a program refuses something (run with cmake -P): it exits with code RC and its standard
# error matches the regex ERR.
#   -DEXE=<program> "-DARGS=<args;...>" -DRC=<exit code> "-DERR=<regex>" [-DDIR=<working dir>]
if(NOT DIR)
  set(DIR .)
endif()
execute_process(COMMAND ${EXE} ${ARGS} WORKING_DIRECTORY ${DIR} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL RC OR NOT err MATCHES "${ERR}")
  message(FATAL_ERROR "${EXE} ${ARGS}: expected exit code ${RC} and '${ERR}' on stderr, got ${rc}:\n${out}\n${err}")
endif()
