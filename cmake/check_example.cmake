# ctest check of an example or the demo (run with cmake -P): it exits 0, its output says what the
# example promises, and the pictures it says it wrote exist and hold what they should.
#   -DEXE=<program> -DDIR=<working dir> ["-DARGS=<args>"] "-DEXPECT=<regex;...>" ["-DFILES=<file;...>"]
#   ["-DFILE_EXPECT=<regex;...>"]
# Each EXPECT regex must match the standard output; each FILES file (relative to DIR) must exist, be
# written by this run, and match every FILE_EXPECT regex.
foreach(f IN LISTS FILES)
  file(REMOVE ${DIR}/${f})
endforeach()
execute_process(COMMAND ${EXE} ${ARGS} WORKING_DIRECTORY ${DIR} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${EXE} exited ${rc}:\n${out}\n${err}")
endif()
foreach(re IN LISTS EXPECT)
  if(NOT out MATCHES "${re}")
    message(FATAL_ERROR "the output does not match '${re}':\n${out}")
  endif()
endforeach()
foreach(f IN LISTS FILES)
  if(NOT EXISTS ${DIR}/${f})
    message(FATAL_ERROR "${f} was not written:\n${out}")
  endif()
  file(READ ${DIR}/${f} content)
  foreach(re IN LISTS FILE_EXPECT)
    if(NOT content MATCHES "${re}")
      message(FATAL_ERROR "${f} does not match '${re}'")
    endif()
  endforeach()
endforeach()
