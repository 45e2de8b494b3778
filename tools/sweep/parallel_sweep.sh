#!/usr/bin/env bash
# A closed-loop sweep on one machine with GNU parallel (Debian: apt-get install parallel): hype_simulate
# runs as N shards, at most J at a time, each on its own slice of the episodes (--shard i/N: episode k
# goes to shard k mod N), and the shards' CSV and JSONL files are merged (tools/sweep/merge_shards.sh).
#
#   tools/sweep/parallel_sweep.sh [-n SHARDS] [-j JOBS] [-o OUT_DIR] [-x HYPE_SIMULATE] -- [hype_simulate arguments]
#
# Defaults: 4 shards, as many jobs as cores, OUT_DIR sweep-out, ./build/tools/hype_simulate. Each shard
# writes OUT_DIR/shard-<i>.{csv,jsonl,log}. A shard whose hype_simulate exits 0 or 1 (1: an unreadable
# file or a failed episode, both in its log and CSV) counts as done; any other exit fails the sweep.
set -euo pipefail
shards=4
jobs=$(nproc)
out=sweep-out
exe=./build/tools/hype_simulate
while [ $# -gt 0 ]; do
  case "$1" in
    -n) shards="$2"; shift 2 ;;
    -j) jobs="$2"; shift 2 ;;
    -o) out="$2"; shift 2 ;;
    -x) exe="$2"; shift 2 ;;
    --) shift; break ;;
    *) echo "parallel_sweep: unknown option $1 (hype_simulate's arguments go after --)" >&2; exit 2 ;;
  esac
done
case "$shards" in ''|*[!0-9]*) echo "parallel_sweep: -n needs a positive number" >&2; exit 2 ;; esac
case "$jobs" in ''|*[!0-9]*) echo "parallel_sweep: -j needs a positive number" >&2; exit 2 ;; esac
if [ "$shards" -lt 1 ] || [ "$jobs" -lt 1 ]; then echo "parallel_sweep: -n and -j must be at least 1" >&2; exit 2; fi
command -v parallel >/dev/null || { echo "parallel_sweep: GNU parallel is not installed (apt-get install parallel)" >&2; exit 2; }
[ -x "$exe" ] || { echo "parallel_sweep: $exe is not an executable (build hype_simulate, or pass -x)" >&2; exit 2; }
mkdir -p "$out"
rm -f "$out"/shard-*.csv "$out"/shard-*.jsonl "$out"/shard-*.log
# {} is the shard index; the exit code 1 is mapped to 0 (see above).
seq 0 $((shards - 1)) | parallel --will-cite --halt now,fail=1 -j "$jobs" --joblog "$out/joblog" \
  "\"$exe\" $(printf '%q ' "$@") --quiet --shard {}/$shards --csv \"$out/shard-{}.csv\" --jsonl \"$out/shard-{}.jsonl\" \
     > \"$out/shard-{}.log\" 2>&1; rc=\$?; [ \$rc -le 1 ]"
"$(dirname "$0")/merge_shards.sh" "$out"
