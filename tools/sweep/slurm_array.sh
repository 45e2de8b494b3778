#!/usr/bin/env bash
# A closed-loop sweep on a Slurm cluster: one array task per shard of hype_simulate, then a merge.
#
#   sbatch --array=0-31 tools/sweep/slurm_array.sh /path/to/scenes sweep-out --reactive --non-reactive
#   # when every task has ended (or: sbatch --dependency=afterany:<array job id> ...):
#   tools/sweep/merge_shards.sh sweep-out
#
# Arguments: the scenes (a folder or files), the output folder, then any other hype_simulate arguments.
# The shard count is the array's size (SLURM_ARRAY_TASK_COUNT); task i writes OUT/shard-i.{csv,jsonl,log}.
# HYPE_SIMULATE names the executable (default ./build/tools/hype_simulate, relative to the submit folder).
#SBATCH --job-name=hype-sim
#SBATCH --cpus-per-task=1
#SBATCH --mem=2G
#SBATCH --time=01:00:00
#SBATCH --output=hype-sim-%A_%a.out
set -euo pipefail
scenes="${1:?usage: slurm_array.sh SCENES OUT_DIR [hype_simulate arguments]}"
out="${2:?usage: slurm_array.sh SCENES OUT_DIR [hype_simulate arguments]}"
shift 2
: "${SLURM_ARRAY_TASK_ID:?run with sbatch --array=0-(N-1)}"
: "${SLURM_ARRAY_TASK_COUNT:?run with sbatch --array=0-(N-1)}"
exe="${HYPE_SIMULATE:-./build/tools/hype_simulate}"
mkdir -p "$out"
i="$SLURM_ARRAY_TASK_ID"
rc=0
"$exe" "$scenes" "$@" --quiet --shard "$i/$SLURM_ARRAY_TASK_COUNT" --csv "$out/shard-$i.csv" --jsonl "$out/shard-$i.jsonl" \
  > "$out/shard-$i.log" 2>&1 || rc=$?
# 1: an unreadable file or a failed episode (in the log and the CSV); the shard's output is complete.
[ "$rc" -le 1 ]
