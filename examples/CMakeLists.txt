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
  target_link_libraries(hype_demo PRIVATE hype::hype hype::io)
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
  # Its command line: --help, an unknown option, a broken file (one line, exit code 1).
  add_test(NAME example.demo_cli
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_demo> -DNAME=hype_demo -DOUT=${CMAKE_CURRENT_BINARY_DIR}/demo_cli
            -P ${PROJECT_SOURCE_DIR}/cmake/check_cli.cmake)
endif()
