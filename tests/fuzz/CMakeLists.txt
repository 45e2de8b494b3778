# libFuzzer targets (docs/testing.md, "Fuzzing"): configure with Clang and -DHYPE_FUZZ=ON.
#   hype_fuzz_commonroad    the CommonRoad reader and the scene model built from it
#   hype_fuzz_safetensors   the safetensors reader and both networks loaded from it
#   hype_fuzz_split         the tools' split file (tools/split.hpp; nlohmann/json)
#   hype_fuzz_options       --set KEY=VALUE (experiments/config_fields.hpp) and the tools' numbers (tools/numbers.hpp)
#   hype_fuzz_score         hype_predict --score (tools/score.hpp)
#   hype_fuzz_solution      the CommonRoad solution writer's inputs
#   hype_fuzz_planner_case  one planning cycle on a case from arbitrary tracks
# Built with libFuzzer, AddressSanitizer and UndefinedBehaviorSanitizer (HYPE_FUZZ_SANITIZE). Like any
# libFuzzer program, each fuzzes when given a corpus folder and runs the files given as arguments once;
# ctest runs every seed of corpus/<target>/ once (fuzz.<target>_seeds).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "HYPE_FUZZ needs Clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++")
endif()
if(NOT TARGET hype::io)
  message(FATAL_ERROR "HYPE_FUZZ needs the component hype::io (pugixml) for the CommonRoad target")
endif()
set(HYPE_FUZZ_SANITIZE "fuzzer,address,undefined" CACHE STRING "-fsanitize= list of the fuzz targets")
find_package(nlohmann_json 3 CONFIG REQUIRED)  # the tools' JSON (split, score): Debian's nlohmann-json3-dev
set(HYPE_FUZZ_TARGETS commonroad safetensors split options score solution planner_case)
foreach(name IN LISTS HYPE_FUZZ_TARGETS)
  add_executable(hype_fuzz_${name} ${name}_fuzz.cpp)
  target_link_libraries(hype_fuzz_${name} PRIVATE hype::hype hype::io nlohmann_json::nlohmann_json)
  target_include_directories(hype_fuzz_${name} PRIVATE ${PROJECT_SOURCE_DIR}/tools)
  hype_target_defaults(hype_fuzz_${name})
  target_compile_options(hype_fuzz_${name} PRIVATE -fsanitize=${HYPE_FUZZ_SANITIZE} -fno-sanitize-recover=all
                                                   -fno-omit-frame-pointer -g)
  target_link_options(hype_fuzz_${name} PRIVATE -fsanitize=${HYPE_FUZZ_SANITIZE})
  if(HYPE_BUILD_TESTS)
    file(GLOB seeds ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}/*)
    add_test(NAME fuzz.${name}_seeds COMMAND hype_fuzz_${name} -rss_limit_mb=2048 ${seeds})
  endif()
endforeach()
