# hype_predict on a few bundled cases: it must exit 0, score the cases it says it scored, and score the
# truth against itself perfectly at every horizon (PR-AUC and soft-IoU 1, ECE and Brier 0), which fails
# when the truth and the predictions are not compared cell for cell on the same grid and step.
#   cmake -DEXE=<hype_predict> -DNN=<tests/data/nn> -DSPLIT=<tools/train/split.json> -P check_predict.cmake
execute_process(COMMAND ${EXE} --max-cases 3 --quiet RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "hype_predict failed (${rc}): ${out} ${err}")
endif()
if(NOT out MATCHES "3 cases")
  message(FATAL_ERROR "hype_predict did not score 3 cases:\n${out}")
endif()
set(perfect "1\\.000 / 1\\.000 / 0\\.0000 / 0\\.0000")
if(NOT out MATCHES "truth \\(check\\) +${perfect} ${perfect} ${perfect} ${perfect}")
  message(FATAL_ERROR "the truth does not score perfectly against itself:\n${out}")
endif()
# A prediction is not the truth: the frozen boxes score below 1 at 3 s.
if(out MATCHES "frozen +[0-9.]+ / [0-9.]+ / [0-9.]+ / [0-9.]+ [0-9.]+ / [0-9.]+ / [0-9.]+ / [0-9.]+ 1\\.000")
  message(FATAL_ERROR "the frozen prediction scores a perfect PR-AUC at 3 s:\n${out}")
endif()
foreach(row "lane-following +1 " "lane-following +3 " "idm-lane-following +1 " "constant-velocity +1 ")
  if(NOT out MATCHES "${row}")
    message(FATAL_ERROR "no row '${row}':\n${out}")
  endif()
endforeach()
# A bad option is refused.
execute_process(COMMAND ${EXE} --stride 0 RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
if(rc EQUAL 0 OR NOT err MATCHES "stride")
  message(FATAL_ERROR "hype_predict accepted --stride 0 (${rc}): ${err}")
endif()
# The reference networks from weight files (the random test fixtures: the rows exist and are scored).
execute_process(COMMAND ${EXE} --max-cases 2 --quiet --proposal-weights ${NN}/proposal_route.safetensors
                        --unet-weights ${NN}/unet_paper_channels.safetensors
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "hype_predict with the networks failed (${rc}): ${out} ${err}")
endif()
foreach(row "proposal-net +1 +[0-9]" "proposal-net +3 +[0-9]" "U-Net \\(conditioned on the logged ego\\) +0\\.[0-9]+ /")
  if(NOT out MATCHES "${row}")
    message(FATAL_ERROR "no row '${row}':\n${out}")
  endif()
endforeach()
# A U-Net whose channels do not fit the layout, and a missing weight file, are refused.
execute_process(COMMAND ${EXE} --unet-weights ${NN}/unet_f4.safetensors RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "channels")
  message(FATAL_ERROR "hype_predict accepted a U-Net of other channels (${rc}): ${err}")
endif()
execute_process(COMMAND ${EXE} --proposal-weights ${NN}/no-such-file.safetensors RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
if(NOT rc EQUAL 2 OR NOT err MATCHES "no-such-file")
  message(FATAL_ERROR "hype_predict accepted a missing weight file (${rc}): ${err}")
endif()
# The split: the bundled files on its training list only (Lanker-1_1 and US101-4_1).
execute_process(COMMAND ${EXE} --max-cases 2 --quiet --split ${SPLIT} --part train RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0 OR NOT out MATCHES "2 cases")
  message(FATAL_ERROR "hype_predict with the split (${rc}): ${out} ${err}")
endif()
