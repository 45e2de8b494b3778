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
  add_test(NAME example.${name} COMMAND example_${name} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
endforeach()

# The demo: one HYPE planning cycle on a bundled real scene (the README's main command).
if(TARGET hype::io)
  add_executable(hype_demo demo.cpp)
  set_target_properties(hype_demo PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})  # ./build/hype_demo
  target_link_libraries(hype_demo PRIVATE hype::hype hype::io)
  target_compile_definitions(hype_demo PRIVATE HYPE_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
                            HYPE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
  hype_target_defaults(hype_demo)
  add_test(NAME example.demo COMMAND hype_demo WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties(example.demo PROPERTIES PASS_REGULAR_EXPRESSION "wrote demo.svg")
  add_test(NAME example.demo_learned COMMAND hype_demo --learned WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  # Its command line: --help, an unknown option, a broken file (one line, exit code 1).
  add_test(NAME example.demo_cli
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_demo> -DNAME=hype_demo -DOUT=${CMAKE_CURRENT_BINARY_DIR}/demo_cli
            -P ${PROJECT_SOURCE_DIR}/cmake/check_cli.cmake)
  set_tests_properties(example.demo_learned PROPERTIES PASS_REGULAR_EXPRESSION "the trained networks of .*wrote demo.svg")
endif()
