# Command-line tools. hype_evaluate needs the optional component hype::io.
if(NOT TARGET hype::io)
  message(STATUS "hype: tools skipped (they need hype::io)")
  return()
endif()
# The commit the tools were configured at, for their reports (--report): git's HEAD, "unknown" outside a
# git checkout. It is read when CMake configures, so a commit made since then shows after the next configure.
execute_process(COMMAND git -C ${PROJECT_SOURCE_DIR} rev-parse --short=12 HEAD OUTPUT_VARIABLE hype_git_commit
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE hype_git_failed)
if(hype_git_failed OR NOT hype_git_commit)
  set(hype_git_commit unknown)
endif()
add_executable(hype_evaluate evaluate.cpp)
target_link_libraries(hype_evaluate PRIVATE hype::hype hype::io hype_tool_libs)
target_compile_definitions(hype_evaluate PRIVATE HYPE_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
                          HYPE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models" HYPE_GIT_COMMIT="${hype_git_commit}")
hype_target_defaults(hype_evaluate)
add_executable(hype_predict predict.cpp)
target_link_libraries(hype_predict PRIVATE hype::hype hype::io hype_tool_libs)
target_compile_definitions(hype_predict PRIVATE HYPE_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
hype_target_defaults(hype_predict)
add_executable(hype_export export.cpp)
target_link_libraries(hype_export PRIVATE hype::hype hype::io hype_tool_libs)
target_compile_definitions(hype_export PRIVATE HYPE_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")
hype_target_defaults(hype_export)
add_executable(hype_simulate simulate.cpp)
target_link_libraries(hype_simulate PRIVATE hype::hype hype::io hype_tool_libs)
target_compile_definitions(hype_simulate PRIVATE HYPE_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data"
  HYPE_MODELS_DIR="${PROJECT_SOURCE_DIR}/models" HYPE_GIT_COMMIT="${hype_git_commit}")
hype_target_defaults(hype_simulate)
if(HYPE_BUILD_TESTS)
  # The report pages (--report DIR): written on the bundled scenes, parsed, their links followed and the
  # page rendered in headless Chromium by tools/check_report.py (Debian's python3; not registered without
  # it, skipped without Chromium).
  find_program(hype_report_python NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
  if(hype_report_python)
    add_test(NAME tool.evaluate_report
      COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_evaluate> -DDIR=${CMAKE_CURRENT_BINARY_DIR}/evaluate_report
              "-DARGS=--methods;hype,proposal-only,idm-lane-following,pdm-closed;--max-cases-per-file;6"
              "-DFILES=index.html" "-DPICTURES=cases/*.svg" -DMIN_PICTURES=12 -DPYTHON=${hype_report_python} -DCHECK=${CMAKE_CURRENT_SOURCE_DIR}/check_report.py
              -P ${CMAKE_CURRENT_SOURCE_DIR}/check_report.cmake)
    add_test(NAME tool.simulate_report
      COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_simulate> -DDIR=${CMAKE_CURRENT_BINARY_DIR}/simulate_report
              "-DARGS=--methods;log-replay,idm-lane-following,hype,pdm-closed;--non-reactive;--reactive;--history;1;--min-episode;2;--max-episode;3;--max-episodes;12"
              "-DFILES=index.html" "-DPICTURES=episodes/*_still.svg" -DMIN_PICTURES=24 -DPYTHON=${hype_report_python} -DCHECK=${CMAKE_CURRENT_SOURCE_DIR}/check_report.py
              -P ${CMAKE_CURRENT_SOURCE_DIR}/check_report.cmake)
    set_tests_properties(tool.evaluate_report tool.simulate_report PROPERTIES SKIP_REGULAR_EXPRESSION "check_report: SKIP")
  endif()
  # Smoke test: a few cases of the bundled scenes, every method with the ablations, each planning every
  # case (hype_evaluate exits 1 when a plan fails; check_evaluate_smoke.cmake reads the CSVs).
  set(hype_smoke_methods hype proposal-only tree-search constant-velocity idm-lane-following hype-oracle hype-paper
      hype-no-margin hype-no-brake-candidates hype-max-only hype-no-deviation-cap hype-tight-ties hype-off-road-term
      hype-no-stop-fallback hype-no-hold-fallback hype-no-contact-term hype-no-path-steering hype-no-refine-margin
      hype-no-tie-nominal hype-no-lane-change-margin hype-K1 hype-K2 hype-K6 hype-unconditioned hype-no-traffic-speed
      hype-scored hype-scored-oracle pdm-closed)
  add_test(NAME tool.evaluate_smoke
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_evaluate> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/smoke -DCASES=4
            "-DARGS=--ablations" "-DMETHODS=${hype_smoke_methods}" -P ${CMAKE_CURRENT_SOURCE_DIR}/check_evaluate_smoke.cmake)
  # The trained networks of models/ngsim-realtime as methods, with the paper's ablations.
  set(hype_learned_methods hype-learned proposal-only-learned hype-learned-M0 hype-learned-M1 hype-learned-proposals
      hype-learned-occupancy hype-learned-prior hype-learned-prior-M1 hype-learned-prior-occupancy hype-learned-raise
      hype-learned-raise-occupancy hype-learned-mixed hype-learned-mixed-raise)
  add_test(NAME tool.evaluate_learned
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_evaluate> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/learned -DCASES=2
            "-DARGS=--learned;--no-baselines" "-DMETHODS=${hype_learned_methods}"
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_evaluate_smoke.cmake)
  # --methods keeps the methods named and no other (the log replay's row stays: ROWS counts it).
  add_test(NAME tool.evaluate_methods
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_evaluate> -DOUT=${CMAKE_CURRENT_BINARY_DIR}/methods -DCASES=2
            "-DARGS=--learned;--methods;hype-learned-raise,constant-velocity" "-DMETHODS=hype-learned-raise;constant-velocity"
            -DROWS=3 -P ${CMAKE_CURRENT_SOURCE_DIR}/check_evaluate_smoke.cmake)
  # hype_predict: its rows, and the truth scored against itself perfectly.
  add_test(NAME tool.predict
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_predict> -DNN=${PROJECT_SOURCE_DIR}/tests/data/nn
            -DSPLIT=${CMAKE_CURRENT_SOURCE_DIR}/train/split.json -P ${CMAKE_CURRENT_SOURCE_DIR}/check_predict.cmake)
  # hype_export: the bundled scenes in two shards and through the split, a bad file skipped.
  add_test(NAME tool.export
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_export> -DDATA=${PROJECT_SOURCE_DIR}/tests/data/commonroad
            -DSPLIT=${CMAKE_CURRENT_SOURCE_DIR}/train/split.json -DOUT=${CMAKE_CURRENT_BINARY_DIR}/export
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_export.cmake)
  # A file whose stated speeds disagree with its positions is reported in one line and used all the
  # same (tools/inputs.hpp report_speed_mismatch), by hype_evaluate and hype_simulate.
  add_test(NAME tool.speed_mismatch_reported
    COMMAND ${CMAKE_COMMAND} -DEVALUATE=$<TARGET_FILE:hype_evaluate> -DSIMULATE=$<TARGET_FILE:hype_simulate>
            -DDATA=${PROJECT_SOURCE_DIR}/tests/data/commonroad -DOUT=${CMAKE_CURRENT_BINARY_DIR}/speed_mismatch
            -P ${CMAKE_CURRENT_SOURCE_DIR}/check_speed_mismatch.cmake)
  # Files at other time steps (issue 29): the bundled scenes rewritten at 0.2 s and 0.04 s by a test
  # helper (tests/support/commonroad_variant.hpp) are resampled to 0.1 s on input and give the rows of
  # the originals (check_time_steps.cmake states the tolerances); a folder mixing steps and versions
  # runs through hype_evaluate and hype_simulate.
  add_executable(hype_commonroad_variant ${PROJECT_SOURCE_DIR}/tests/support/commonroad_variant_main.cpp)
  target_link_libraries(hype_commonroad_variant PRIVATE hype::io)
  hype_target_defaults(hype_commonroad_variant)
  add_test(NAME tool.time_steps
    COMMAND ${CMAKE_COMMAND} -DVARIANT=$<TARGET_FILE:hype_commonroad_variant> -DEVALUATE=$<TARGET_FILE:hype_evaluate>
            -DSIMULATE=$<TARGET_FILE:hype_simulate> -DDATA=${PROJECT_SOURCE_DIR}/tests/data/commonroad
            -DOUT=${CMAKE_CURRENT_BINARY_DIR}/time_steps -P ${CMAKE_CURRENT_SOURCE_DIR}/check_time_steps.cmake)
  # Obstacles that are traffic only (pedestrians, bicycles, trains, static obstacles) are named in one line
  # and never planned for (hype::can_be_ego).
  add_test(NAME tool.obstacle_types
    COMMAND ${CMAKE_COMMAND} -DEVALUATE=$<TARGET_FILE:hype_evaluate> -DDATA=${PROJECT_SOURCE_DIR}/tests/data/commonroad
            -DOUT=${CMAKE_CURRENT_BINARY_DIR}/obstacle_types -P ${CMAKE_CURRENT_SOURCE_DIR}/check_obstacle_types.cmake)
  # --max-cases-per-file: the bundled files give 22, 15, 0 and 64 cases; at most 5 of each.
  add_test(NAME tool.evaluate_max_cases_per_file
    COMMAND hype_evaluate ${PROJECT_SOURCE_DIR}/tests/data/commonroad --methods idm-lane-following --max-cases-per-file 5 --quiet)
  set_tests_properties(tool.evaluate_max_cases_per_file PROPERTIES PASS_REGULAR_EXPRESSION "4 files \\(0 unreadable\\), 15 cases")
  # A truncated split file (tools/inputs.hpp split_part) is refused with exit code 2 and a message that
  # names the file by its path (it once printed freed memory there: the JSON reader kept a reference to
  # a temporary name).
  set(hype_truncated_split ${PROJECT_SOURCE_DIR}/tests/data/split/truncated-split.json)
  string(REGEX REPLACE "([][+.*?()^$|{}\\\\])" "\\\\\\1" hype_truncated_split_re "${hype_truncated_split}")
  add_test(NAME tool.export_split_truncated
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_export>
            "-DARGS=${PROJECT_SOURCE_DIR}/tests/data/commonroad/USA_Lanker-1_1_T-1.xml;--out;${CMAKE_CURRENT_BINARY_DIR}/export_split_truncated;--split;${hype_truncated_split};--part;train;--quiet"
            -DRC=2 "-DERR=hype_export: ${hype_truncated_split_re}: the split file is not valid JSON of the expected form: "
            -P ${PROJECT_SOURCE_DIR}/cmake/check_fails.cmake)
  # The per-site tables, the summary and per-case files, and a bad file skipped with a message.
  add_test(NAME tool.evaluate_outputs
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_evaluate> -DDATA=${PROJECT_SOURCE_DIR}/tests/data/commonroad
            -DOUT=${CMAKE_CURRENT_BINARY_DIR}/evaluate_outputs -P ${CMAKE_CURRENT_SOURCE_DIR}/check_evaluate.cmake)
  # Every tool's command line: --help, an unknown option, a broken file beside a good one, --strict.
  set(hype_good ${PROJECT_SOURCE_DIR}/tests/data/commonroad/USA_Lanker-1_1_T-1.xml)
  # hype_simulate on the bundled scenes (4 s long: 1 s of history, episodes of 2 to 3 s): every method
  # drives every episode, one CSV row per episode and method.
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/simulate)
  add_test(NAME tool.simulate_smoke
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_simulate> -DDIR=${CMAKE_CURRENT_BINARY_DIR}/simulate
            "-DARGS=${PROJECT_SOURCE_DIR}/tests/data/commonroad;--quiet;--history;1;--min-episode;2;--max-episode;3;--max-episodes;3;--csv;sim.csv"
            "-DEXPECT=3 episodes .shard 0/1;USA_Lanker;overall;  log-replay +3 +0 ;  constant-velocity +3 +0 ;  idm-lane-following +3 +0 ;  hype +3 +0 "
            -DFILES=sim.csv "-DFILE_EXPECT=^file,site,scene,ego,start_step,steps,method,mode,failed,score,at_fault_collision,;,log-replay,nr,0,;,hype,nr,0,"
            -P ${PROJECT_SOURCE_DIR}/cmake/check_example.cmake)
  # The closed-loop oracle and the scored hybrid (issue 28): both drive; the oracle is refused in
  # reactive traffic, where the log's future is not the truth.
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/simulate_oracle)
  add_test(NAME tool.simulate_oracle_and_scored
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_simulate> -DDIR=${CMAKE_CURRENT_BINARY_DIR}/simulate_oracle
            "-DARGS=${hype_good};--quiet;--history;1;--min-episode;2;--max-episode;3;--max-episodes;2;--methods;hype-oracle,hype-scored,hype-scored-oracle,pdm-closed"
            "-DEXPECT=2 episodes .shard 0/1;  hype-oracle +2 +0 ;  hype-scored +2 +0 ;  hype-scored-oracle +2 +0 ;  pdm-closed +2 +0 "
            -P ${PROJECT_SOURCE_DIR}/cmake/check_example.cmake)
  # Faults in the closed loop (issue 32): each fault method fails its episodes at their fourth step with
  # the reason, the other method drives on, and two shards merged hold the unsharded run's rows.
  add_test(NAME tool.simulate_faults
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_simulate> -DMERGE=${CMAKE_CURRENT_SOURCE_DIR}/sweep/merge_shards.sh
            -DDIR=${CMAKE_CURRENT_BINARY_DIR}/simulate_faults -DFILE=${PROJECT_SOURCE_DIR}/tests/data/commonroad/USA_Peach-4_8_T-1.xml -P ${CMAKE_CURRENT_SOURCE_DIR}/check_faults.cmake)
  add_test(NAME tool.simulate_oracle_not_reactive COMMAND hype_simulate ${hype_good} --methods hype,hype-oracle --reactive)
  set_tests_properties(tool.simulate_oracle_not_reactive PROPERTIES
    PASS_REGULAR_EXPRESSION "hype-oracle: the oracle reads the log's future, which is the truth only in non-reactive traffic")
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/simulate_learned)
  # hype_simulate with one of hype_evaluate --learned's methods other than hype-learned (the shipped weights).
  add_test(NAME tool.simulate_learned
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_simulate> -DDIR=${CMAKE_CURRENT_BINARY_DIR}/simulate_learned
            "-DARGS=${hype_good};--quiet;--history;1;--min-episode;2;--max-episode;3;--max-episodes;1;--methods;hype-learned-raise-occupancy"
            "-DEXPECT=1 episodes .shard 0/1;  hype-learned-raise-occupancy +1 +0 "
            -P ${PROJECT_SOURCE_DIR}/cmake/check_example.cmake)
  # hype_simulate --animate / --still: the second episode of the bundled Lankershim file driven by hype
  # (the first method), as an animated SVG and a still of step 10 (check_animate.cmake).
  add_test(NAME tool.simulate_animate
    COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_simulate> -DDIR=${CMAKE_CURRENT_BINARY_DIR}/simulate_animate
            "-DARGS=${hype_good};--quiet;--history;1;--min-episode;2;--max-episode;3;--max-episodes;2;--methods;hype,constant-velocity;--animate;episode.svg;--animate-episode;1;--still;still.svg;--still-step;10"
            -DANIMATION=episode.svg -DSTILL=still.svg -P ${CMAKE_CURRENT_SOURCE_DIR}/check_animate.cmake)
  # A sweep on one machine with GNU parallel (tools/sweep/parallel_sweep.sh, docs/closed-loop.md): three
  # shards merged hold the rows of one unsharded run (the 5 episodes of a bundled Peachtree file; no
  # --max-episodes, which caps each shard).
  find_program(HYPE_GNU_PARALLEL parallel)
  if(HYPE_GNU_PARALLEL)
    add_test(NAME tool.sweep_parallel
      COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:hype_simulate> -DSWEEP=${CMAKE_CURRENT_SOURCE_DIR}/sweep/parallel_sweep.sh
              -DDIR=${CMAKE_CURRENT_BINARY_DIR}/sweep
              "-DARGS=${PROJECT_SOURCE_DIR}/tests/data/commonroad/USA_Peach-4_8_T-1.xml;--history;1;--min-episode;2;--max-episode;3;--methods;constant-velocity,idm-lane-following,hype;--reactive;--non-reactive"
              -P ${CMAKE_CURRENT_SOURCE_DIR}/check_sweep.cmake)
  else()
    message(STATUS "hype: tool.sweep_parallel skipped (GNU parallel not found: apt-get install parallel)")
  endif()
  foreach(tool hype_evaluate hype_predict hype_export hype_simulate)
    set(extra "--quiet")
    if(tool STREQUAL "hype_simulate")
      set(extra "--quiet;--history;1;--min-episode;2;--max-episodes;1;--methods;constant-velocity")
    elseif(tool STREQUAL "hype_evaluate")
      set(extra "--quiet;--no-baselines;--max-cases;2")
    elseif(tool STREQUAL "hype_predict")
      set(extra "--quiet;--max-cases;2")
    elseif(tool STREQUAL "hype_export")
      set(extra "--quiet;--max-cases;2;--out;${CMAKE_CURRENT_BINARY_DIR}/cli_${tool}/out")
    endif()
    add_test(NAME tool.cli_${tool}
      COMMAND ${CMAKE_COMMAND} -DEXE=$<TARGET_FILE:${tool}> -DNAME=${tool} -DGOOD=${hype_good}
              -DOUT=${CMAKE_CURRENT_BINARY_DIR}/cli_${tool} "-DEXTRA=${extra}" -P ${PROJECT_SOURCE_DIR}/cmake/check_cli.cmake)
  endforeach()
  # --methods lists (tools/cli.hpp, the same rule in every tool): an empty name and one name too many are
  # usage errors.
  string(REPEAT "hype," 256 hype_257_names)
  add_test(NAME tool.simulate_methods_bounds COMMAND hype_simulate ${hype_good} --methods ${hype_257_names}hype)
  set_tests_properties(tool.simulate_methods_bounds PROPERTIES PASS_REGULAR_EXPRESSION "--methods: more than 256 names")
  add_test(NAME tool.simulate_methods_empty COMMAND hype_simulate ${hype_good} --methods hype,,constant-velocity)
  set_tests_properties(tool.simulate_methods_empty PROPERTIES PASS_REGULAR_EXPRESSION "--methods: an empty name")
  add_test(NAME tool.evaluate_methods_bounds COMMAND hype_evaluate ${hype_good} --methods ${hype_257_names}hype)
  set_tests_properties(tool.evaluate_methods_bounds PROPERTIES PASS_REGULAR_EXPRESSION "--methods: more than 256 names")
  add_test(NAME tool.evaluate_methods_empty COMMAND hype_evaluate ${hype_good} --methods hype,)
  set_tests_properties(tool.evaluate_methods_empty PROPERTIES PASS_REGULAR_EXPRESSION "--methods: an empty name")
  # The Python side of the training data (tools/train: the Dataset, the metrics against the C++ ones,
  # the split), when the interpreter has torch, numpy and pytest (Debian's /usr/bin/python3 with
  # python3-torch, python3-numpy, python3-pytest); otherwise not registered: the C++ tests never need it.
  set(HYPE_TRAIN_PYTHON /usr/bin/python3 CACHE FILEPATH "Python interpreter with torch, numpy and pytest for the tools/train tests")
  execute_process(COMMAND ${HYPE_TRAIN_PYTHON} -c "import torch, numpy, pytest" RESULT_VARIABLE hype_py_rc OUTPUT_QUIET ERROR_QUIET)
  if(hype_py_rc EQUAL 0)
    get_filename_component(hype_shared ${PROJECT_SOURCE_DIR}/../shared ABSOLUTE)
    add_test(NAME python.train
      COMMAND ${CMAKE_COMMAND} -E env HYPE_EXPORT=$<TARGET_FILE:hype_export> HYPE_PREDICT=$<TARGET_FILE:hype_predict>
              HYPE_SHARED=${hype_shared} OMP_NUM_THREADS=1 PYTHONDONTWRITEBYTECODE=1
              ${HYPE_TRAIN_PYTHON} -m pytest -q -p no:cacheprovider -rs ${CMAKE_CURRENT_SOURCE_DIR}/train)
    # pytest's exit code 5: no test collected.
    set_tests_properties(python.train PROPERTIES SKIP_RETURN_CODE 5)
  else()
    message(STATUS "hype: python.train not registered (${HYPE_TRAIN_PYTHON} lacks torch, numpy or pytest)")
  endif()
endif()
