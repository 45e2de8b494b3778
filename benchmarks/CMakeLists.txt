find_package(benchmark REQUIRED)
file(GLOB hype_bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
add_executable(hype_bench ${hype_bench_sources})
target_link_libraries(hype_bench PRIVATE hype::hype benchmark::benchmark benchmark::benchmark_main)
if(TARGET hype::io)
  target_link_libraries(hype_bench PRIVATE hype::io)
endif()
hype_target_defaults(hype_bench)

# Data directories for the benchmarks that read scenes (the same as the tests'): the bundled test data,
# and the optional shared data set (absent for users: such benchmarks fall back to bundled or synthetic
# scenes at run time, so only the paths are compiled in).
set(HYPE_TEST_DATA_DIR ${PROJECT_SOURCE_DIR}/tests/data)
get_filename_component(HYPE_SHARED_DIR_DEFAULT ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)
set(HYPE_SHARED_DIR ${HYPE_SHARED_DIR_DEFAULT} CACHE PATH "Optional shared data directory (../shared)")
target_compile_definitions(hype_bench PRIVATE
  HYPE_TEST_DATA_DIR="${HYPE_TEST_DATA_DIR}" HYPE_SHARED_DIR="${HYPE_SHARED_DIR}"
  HYPE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models")

if(HYPE_NATIVE AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(hype_bench PRIVATE -march=native)
endif()
