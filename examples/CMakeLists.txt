# Every examples/NN_name.cpp is a tutorial program; each is built and run as a test. Examples that use
# the optional component hype::io (they include <hype/io/...>) are skipped when it is not available.
file(GLOB hype_examples CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/[0-9][0-9]_*.cpp)
foreach(src IN LISTS hype_examples)
  get_filename_component(name ${src} NAME_WE)
  file(STRINGS ${src} uses_io REGEX "#include <hype/io/")
  if(uses_io AND NOT TARGET hype::io)
    message(STATUS "hype: example ${name} skipped (needs hype::io)")
    continue()
  endif()
  add_executable(example_${name} ${src})
  set_target_properties(example_${name} PROPERTIES OUTPUT_NAME ${name})
  target_link_libraries(example_${name} PRIVATE hype::hype)
  if(uses_io)
    target_link_libraries(example_${name} PRIVATE hype::io)
  endif()
  target_compile_definitions(example_${name} PRIVATE HYPE_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
  hype_target_defaults(example_${name})
endforeach()

# Each example runs as a test that checks what it promises (cmake/check_example.cmake: exit code 0, the
# lines below in its output, the pictures it writes).
set(hype_num "[0-9]+\\.[0-9]+")
set(hype_expect_01_bicycle
    "turning radius L / tan\\(0\\.1\\) = 26\\.91 m"                      # the bicycle's geometry
    "0\\.6 s  applied accel 3\\.00  steer 0\\.60"                          # the limits clamp the request
    "re-simulated, the largest distance to a waypoint is 0\\.0[0-4][0-9]* m")  # the inverse, within 5 cm
set(hype_expect_02_refine_proposal
    "exact  policy: proposal cost +${hype_num} -> refined cost +[0-4]\\.[0-9]+ "  # from about 60 to below 5
    "fast   policy: proposal cost +${hype_num} -> refined cost +[0-4]\\.[0-9]+ "
    "refined y = [+-]2\\.[0-9]+ m \\(exact\\), [+-]2\\.[0-9]+ m \\(fast\\)")  # beside the obstacle
set(hype_expect_03_real_scene
    "scene USA_Lanker-1_1_T-1: 91 lanes, 24 agents"
    "proposal route, 1\\.00 x" "proposal left lane" "X has 26 channels" "agent\\(s\\) yield to the proposal"
    "wrote real_scene.svg")
set(hype_files_03_real_scene real_scene.svg)
set(hype_expect_04_plug_in_your_model
    "lambda models: plan ends at \\(${hype_num}, -?${hype_num}\\) m, cost ${hype_num}"
    "reference networks \\(untrained\\): 3 proposals, plan ends at")
foreach(src IN LISTS hype_examples)
  get_filename_component(name ${src} NAME_WE)
  if(NOT TARGET example_${name})
    continue()
  endif()
  if(NOT DEFINED hype_expect_${name})
    message(FATAL_ERROR "examples/CMakeLists.txt: say what example ${name} promises (hype_expect_${name})")
  endif()
  add_test(NAME example.${name}
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:example_${name}> -DDIR=${CMAKE_CURRENT_BINARY_DIR}
            "-DEXPECT=${hype_expect_${name}}" "-DFILES=${hype_files_${name}}" "-DFILE_EXPECT=<svg;</svg>"
            -P ${PROJECT_SOURCE_DIR}/cmake/check_example.cmake)
endforeach()

# The demo: one HYPE planning cycle on a bundled real scene (the README's main command).
if(TARGET hype::io)
  add_executable(hype_demo demo.cpp)
  set_target_properties(hype_demo PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})  # ./build/hype_demo
  target_link_libraries(hype_demo PRIVATE hype::hype hype::io hype_tool_libs)
  target_compile_definitions(hype_demo PRIVATE HYPE_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
                            HYPE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
  hype_target_defaults(hype_demo)
  # The demo plans three candidates, the plan misses every logged agent, and the picture shows the plan
  # (red) over the occupancy.
  set(hype_demo_expect "plug-ins: lane-following proposals" "\\* [0-2]  " "hype plan +collision no "
      "stage timings \\(one core\\)" "wrote demo.svg")
  add_test(NAME example.demo
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_demo> -DDIR=${CMAKE_CURRENT_BINARY_DIR}
            "-DEXPECT=${hype_demo_expect}" -DFILES=demo.svg "-DFILE_EXPECT=<svg;stroke=\"#d62728\";</svg>"
            -P ${PROJECT_SOURCE_DIR}/cmake/check_example.cmake)
  set(hype_demo_expect "plug-ins: the trained networks of " "\\* [0-2]  proposal net" "hype plan +collision no "
      "wrote demo.svg")
  add_test(NAME example.demo_learned
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_demo> -DDIR=${CMAKE_CURRENT_BINARY_DIR}/learned -DARGS=--learned
            "-DEXPECT=${hype_demo_expect}" -DFILES=demo.svg "-DFILE_EXPECT=<svg;stroke=\"#d62728\";</svg>"
            -P ${PROJECT_SOURCE_DIR}/cmake/check_example.cmake)
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/learned)
  # The bundled scene's planning problem as a CommonRoad solution file (KS, vehicle type 2, SM1): 31 states
  # from its initial step, one per 0.1 s.
  set(hype_demo_expect "planning problem 1215 at step 0" "plan: candidate [0-2] "
      "wrote demo_solution\\.xml: 31 states, steps 0 to 30 \\(3\\.0 s at 0\\.10 s\\), benchmark id KS2:SM1:USA_Lanker-1_1_T-1:2018b")
  add_test(NAME example.demo_solution
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_demo> -DDIR=${CMAKE_CURRENT_BINARY_DIR}/solution
            "-DARGS=--solution;demo_solution.xml" "-DEXPECT=${hype_demo_expect}" -DFILES=demo_solution.xml
            "-DFILE_EXPECT=<CommonRoadSolution benchmark_id=\"KS2:SM1:USA_Lanker-1_1_T-1:2018b\";<ksTrajectory planningProblem=\"1215\">;<time>30</time>;</CommonRoadSolution>"
            -P ${PROJECT_SOURCE_DIR}/cmake/check_example.cmake)
  set_tests_properties(example.demo_solution PROPERTIES FIXTURES_SETUP hype_demo_solution)
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/solution)
  # A scenario without a planning problem: one line naming the file, exit code 1, no file written.
  add_test(NAME example.demo_solution_without_problem
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_demo> -DDIR=${CMAKE_CURRENT_BINARY_DIR}/solution
            "-DARGS=--solution;no_problem.xml;${PROJECT_SOURCE_DIR}/tests/fuzz/corpus/commonroad/lankershim_trimmed.xml" -DRC=1
            "-DERR=^hype_demo: [^\n]*lankershim_trimmed\.xml: the scenario has no planning problem[^\n]*\n$"
            -P ${PROJECT_SOURCE_DIR}/cmake/check_fails.cmake)
  # The written file against CommonRoad's solution schema, where the optional shared data (../shared) has
  # it and xmllint (Debian: libxml2-utils) is installed.
  if(NOT DEFINED HYPE_SHARED_DIR)
    get_filename_component(HYPE_SHARED_DIR_DEFAULT ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)
    set(HYPE_SHARED_DIR ${HYPE_SHARED_DIR_DEFAULT} CACHE PATH "Optional shared data directory (../shared)")
  endif()
  set(hype_solution_schema ${HYPE_SHARED_DIR}/data/commonroad-schemas/CommonRoadSolution_schema.xsd)
  find_program(HYPE_XMLLINT xmllint)
  if(HYPE_XMLLINT AND EXISTS ${hype_solution_schema})
    add_test(NAME example.demo_solution_schema
      COMMAND ${HYPE_XMLLINT} --noout --schema ${hype_solution_schema} ${CMAKE_CURRENT_BINARY_DIR}/solution/demo_solution.xml)
    set_tests_properties(example.demo_solution_schema PROPERTIES FIXTURES_REQUIRED hype_demo_solution)
  else()
    message(STATUS "hype: test example.demo_solution_schema skipped (needs xmllint and ${hype_solution_schema})")
  endif()
  # Its command line: --help, an unknown option, a broken file (one line, exit code 1).
  add_test(NAME example.demo_cli
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_demo> -DNAME=hype_demo -DOUT=${CMAKE_CURRENT_BINARY_DIR}/demo_cli
            -P ${PROJECT_SOURCE_DIR}/cmake/check_cli.cmake)
endif()
