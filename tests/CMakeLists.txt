find_package(GTest REQUIRED)
include(GoogleTest)

# Test data bundled with the project, and the optional shared data set (present for developers and CI,
# absent for users: tests that need it skip with a message).
set(HYPE_TEST_DATA_DIR ${PROJECT_SOURCE_DIR}/tests/data)
get_filename_component(HYPE_SHARED_DIR_DEFAULT ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)
set(HYPE_SHARED_DIR ${HYPE_SHARED_DIR_DEFAULT} CACHE PATH "Optional shared data directory (../shared)")

# One test executable per module folder tests/<module>/, made of its *_test.cpp files. By default they
# are compiled as one translation unit per module (a unity build): the files of a module instantiate the
# same planner and network templates, which a unity build compiles once (the test build takes well under
# half the time). Test files therefore keep their file-local helpers in distinct names (or in
# tests/support). -DHYPE_UNITY_TESTS=OFF compiles each file alone.
option(HYPE_UNITY_TESTS "Compile each test module as one translation unit" ON)
file(GLOB hype_test_modules LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(module IN LISTS hype_test_modules)
  if(NOT IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${module})
    continue()
  endif()
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*_test.cpp)
  if(NOT sources)
    continue()
  endif()
  if(module STREQUAL "io" AND NOT TARGET hype::io)
    message(STATUS "hype: tests/io skipped (the optional component hype::io needs pugixml)")
    continue()
  endif()
  if(module STREQUAL "tools" AND NOT TARGET hype_tool_libs)
    message(STATUS "hype: tests/tools skipped (the tools are not built)")
    continue()
  endif()
  set(target hype_test_${module})
  add_executable(${target} ${sources})
  target_link_libraries(${target} PRIVATE hype::hype GTest::gtest GTest::gtest_main GTest::gmock)
  if(TARGET hype::io)
    target_link_libraries(${target} PRIVATE hype::io)
  endif()
  if(module STREQUAL "tools")
    target_link_libraries(${target} PRIVATE hype_tool_libs)
  endif()
  target_compile_definitions(${target} PRIVATE
    HYPE_TEST_DATA_DIR="${HYPE_TEST_DATA_DIR}" HYPE_SHARED_DIR="${HYPE_SHARED_DIR}"
    HYPE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")
  hype_target_defaults(${target})
  if(HYPE_UNITY_TESTS)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
    # A file that defines a configuration macro before its includes (tests/nn/no_dispatch_test.cpp:
    # HYPE_NN_NO_DISPATCH) must stay a translation unit of its own.
    foreach(src IN LISTS sources)
      file(STRINGS ${src} defines_config REGEX "^#define HYPE_NN_NO_DISPATCH")
      if(defines_config)
        set_source_files_properties(${src} PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
      endif()
    endforeach()
  endif()
  gtest_discover_tests(${target} TEST_PREFIX "${module}." DISCOVERY_TIMEOUT 60)
endforeach()

# Every public header compiles on its own.
if(HYPE_HEADER_CHECK)
file(GLOB_RECURSE hype_headers RELATIVE ${PROJECT_SOURCE_DIR}/include CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/include/hype/*.hpp)
set(header_check_sources)
foreach(header IN LISTS hype_headers)
  string(MAKE_C_IDENTIFIER ${header} name)
  set(src ${CMAKE_CURRENT_BINARY_DIR}/header_check/${name}.cpp)
  file(CONFIGURE OUTPUT ${src} CONTENT "#include <${header}>\n#include <${header}>\n")
  list(APPEND header_check_sources ${src})
endforeach()
add_library(hype_header_check OBJECT ${header_check_sources})
target_link_libraries(hype_header_check PRIVATE hype::hype)
if(TARGET hype::io)
  target_link_libraries(hype_header_check PRIVATE hype::io)
endif()
hype_target_defaults(hype_header_check)
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  # A compile-only check: no code generation worth optimizing (the tests compile every header optimized).
  target_compile_options(hype_header_check PRIVATE -O0)
endif()
endif()

# A tiny consumer project, built through add_subdirectory and through find_package on a staged install.
set(consumer_src ${CMAKE_CURRENT_SOURCE_DIR}/consumer_project)
set(consumer_common_options -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER} -DCMAKE_BUILD_TYPE=Release)
add_test(NAME consumer.add_subdirectory
  COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${consumer_src} ${CMAKE_CURRENT_BINARY_DIR}/consumer-subdir
          --build-generator ${CMAKE_GENERATOR}
          --build-options ${consumer_common_options} -DCONSUMER_USE_SUBDIRECTORY=ON
                          -DHYPE_SOURCE_DIR=${PROJECT_SOURCE_DIR}
          --test-command ${CMAKE_CURRENT_BINARY_DIR}/consumer-subdir/consumer)
set(stage ${CMAKE_CURRENT_BINARY_DIR}/consumer-stage)
add_test(NAME consumer.stage_install
  COMMAND ${CMAKE_COMMAND} -E env --unset=DESTDIR ${CMAKE_COMMAND} --install ${PROJECT_BINARY_DIR} --prefix ${stage})
set_tests_properties(consumer.stage_install PROPERTIES FIXTURES_SETUP hype_stage)
add_test(NAME consumer.find_package
  COMMAND ${CMAKE_CTEST_COMMAND} --build-and-test ${consumer_src} ${CMAKE_CURRENT_BINARY_DIR}/consumer-installed
          --build-generator ${CMAKE_GENERATOR}
          --build-options ${consumer_common_options} -DCONSUMER_USE_SUBDIRECTORY=OFF
                          -DCMAKE_PREFIX_PATH=${stage} -DCMAKE_FIND_PACKAGE_NO_PACKAGE_REGISTRY=ON
          --test-command ${CMAKE_CURRENT_BINARY_DIR}/consumer-installed/consumer)
set_tests_properties(consumer.find_package PROPERTIES FIXTURES_REQUIRED hype_stage)

# The module layering of include/hype (cmake/check_layers.cmake, docs/architecture.md), and a fixture tree
# with an upward include that the check must reject.
add_test(NAME layering.include_graph
  COMMAND ${CMAKE_COMMAND} -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/include -P ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake)
add_test(NAME layering.rejects_an_upward_include
  COMMAND ${CMAKE_COMMAND} -DINCLUDE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/data/layering -P ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake)
set_tests_properties(layering.rejects_an_upward_include PROPERTIES
  PASS_REGULAR_EXPRESSION "upward.hpp \\(cost, layer 2\\) includes hype/planner/planner.hpp")
# The umbrella header includes every public header but those it names (cmake/check_umbrella.cmake), and
# a fixture umbrella that forgets one.
add_test(NAME layering.umbrella
  COMMAND ${CMAKE_COMMAND} -DINCLUDE_DIR=${PROJECT_SOURCE_DIR}/include -P ${PROJECT_SOURCE_DIR}/cmake/check_umbrella.cmake)
add_test(NAME layering.umbrella_rejects_a_missing_header
  COMMAND ${CMAKE_COMMAND} -DINCLUDE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/data/umbrella -P ${PROJECT_SOURCE_DIR}/cmake/check_umbrella.cmake)
set_tests_properties(layering.umbrella_rejects_a_missing_header PROPERTIES
  PASS_REGULAR_EXPRESSION "hype/core/forgotten.hpp is neither included")
