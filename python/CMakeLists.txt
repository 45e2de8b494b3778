# The Python module `hype` (docs/python.md): a package folder ${PROJECT_BINARY_DIR}/python/hype holding
# the compiled extension _hype, __init__.py, the type stubs and py.typed. Import it from the build tree
# with PYTHONPATH=<build>/python.
#
# Built with pybind11 through plain CMake (Debian 12: pybind11 2.10.3; the code also builds with 2.12+,
# which NumPy 2 needs). The interpreter defaults to Debian's /usr/bin/python3, which owns Debian's numpy
# and pytest (the first python3 on PATH may be another one); set Python_EXECUTABLE to choose another.

if(NOT TARGET hype::io)
  message(STATUS "hype: the Python module needs hype::io (pugixml); not built")
  return()
endif()
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the hype module")
endif()
find_package(Python 3.8 COMPONENTS Interpreter Development.Module)
if(NOT Python_FOUND)
  message(STATUS "hype: Python development files not found; the Python module is not built")
  return()
endif()
find_package(pybind11 2.10 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "hype: pybind11 not found (Debian: pybind11-dev); the Python module is not built")
  return()
endif()
message(STATUS "hype: Python module for ${Python_EXECUTABLE} (pybind11 ${pybind11_VERSION})")

set(HYPE_PYTHON_PACKAGE_DIR ${PROJECT_BINARY_DIR}/python/hype)
pybind11_add_module(hype_python MODULE NO_EXTRAS src/module.cpp src/bind_scene.cpp src/bind_planner.cpp src/bind_runs.cpp)
set_target_properties(hype_python PROPERTIES OUTPUT_NAME _hype LIBRARY_OUTPUT_DIRECTORY ${HYPE_PYTHON_PACKAGE_DIR})
target_link_libraries(hype_python PRIVATE hype::hype hype::io)
target_compile_definitions(hype_python PRIVATE HYPE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models"
                                               HYPE_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
hype_target_defaults(hype_python)

# The pure-Python part of the package, copied next to the extension.
set(hype_python_files __init__.py __init__.pyi py.typed)
foreach(f IN LISTS hype_python_files)
  configure_file(hype/${f} ${HYPE_PYTHON_PACKAGE_DIR}/${f} COPYONLY)
endforeach()

# The Python tests (tests/python, pytest by Debian's python3-pytest), run by ctest from the build tree.
if(HYPE_BUILD_TESTS)
  # The same planning cycle in C++ alone, for the bit-for-bit comparison and the overhead measurement.
  add_executable(hype_plan_dump ${PROJECT_SOURCE_DIR}/tests/python/plan_dump.cpp)
  target_link_libraries(hype_plan_dump PRIVATE hype::hype hype::io)
  hype_target_defaults(hype_plan_dump)
  execute_process(COMMAND ${Python_EXECUTABLE} -c "import pytest, numpy" RESULT_VARIABLE hype_no_pytest
                  OUTPUT_QUIET ERROR_QUIET)
  if(hype_no_pytest)
    message(STATUS "hype: ${Python_EXECUTABLE} has no pytest or numpy (Debian: python3-pytest, python3-numpy); "
                   "the Python tests are not registered")
  else()
    set(hype_demo_env)
    if(TARGET hype_demo)
      set(hype_demo_env HYPE_DEMO=$<TARGET_FILE:hype_demo>)  # the C++ twin of the solution writer
    endif()
    foreach(t IN ITEMS evaluate simulate)  # the tools whose CSVs hype.evaluate and hype.simulate reproduce
      if(TARGET hype_${t})
        string(TOUPPER ${t} T)
        list(APPEND hype_demo_env HYPE_${T}=$<TARGET_FILE:hype_${t}>)
      endif()
    endforeach()
    # An instrumented extension (HYPE_SANITIZE) needs the sanitizer runtimes loaded before the interpreter
    # starts: they are preloaded, with the leak check off (the interpreter keeps its objects to the end).
    # The runtimes are the compiler's own (GCC: libasan.so, libubsan.so; docs/testing.md).
    set(hype_sanitizer_env)
    if(HYPE_SANITIZE)
      set(hype_preload)
      foreach(pair "address=asan" "undefined=ubsan")
        string(REPLACE "=" ";" pair "${pair}")
        list(GET pair 0 check)
        list(GET pair 1 lib)
        if(HYPE_SANITIZE MATCHES "${check}")
          execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=lib${lib}.so OUTPUT_VARIABLE path
                          OUTPUT_STRIP_TRAILING_WHITESPACE)
          if(NOT IS_ABSOLUTE "${path}" OR NOT EXISTS "${path}")
            message(FATAL_ERROR "hype: HYPE_SANITIZE=${HYPE_SANITIZE} with the Python tests needs lib${lib}.so of "
                                "${CMAKE_CXX_COMPILER}, not found (${path}); configure with -DHYPE_PYTHON=OFF")
          endif()
          list(APPEND hype_preload "${path}")
        endif()
      endforeach()
      list(JOIN hype_preload ":" hype_preload)
      set(hype_sanitizer_env LD_PRELOAD=${hype_preload} ASAN_OPTIONS=detect_leaks=0:abort_on_error=1
                             UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 HYPE_SANITIZED=1)
    endif()
    add_test(NAME python.pytest
      COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_BINARY_DIR}/python ${hype_demo_env} ${hype_sanitizer_env}
              HYPE_PLAN_DUMP=$<TARGET_FILE:hype_plan_dump> HYPE_DATA_DIR=${PROJECT_SOURCE_DIR}/tests/data
              HYPE_SHARED_DIR=${HYPE_SHARED_DIR} HYPE_SOURCE_DIR=${PROJECT_SOURCE_DIR}
              ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/tests/python
      WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
    # The package as a user installs it (tests/python/check_wheel.py): the wheel built by setup.py (with this
    # build's extension), installed into a fresh venv, used from outside the tree with no PYTHONPATH.
    execute_process(COMMAND ${Python_EXECUTABLE} -c "import build, ensurepip, setuptools, wheel" RESULT_VARIABLE hype_no_wheel
                    OUTPUT_QUIET ERROR_QUIET)
    if(hype_no_wheel)
      message(STATUS "hype: ${Python_EXECUTABLE} cannot build and install a wheel (Debian: python3-build python3-venv "
                     "python3-setuptools python3-wheel); the test python.wheel is not registered")
    else()
      add_test(NAME python.wheel
        COMMAND ${CMAKE_COMMAND} -E env ${hype_sanitizer_env} ${Python_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/python/check_wheel.py
                ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/wheel_check)
      set_tests_properties(python.wheel PROPERTIES TIMEOUT 1200)
    endif()
  endif()
endif()
