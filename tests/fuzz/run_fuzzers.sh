#!/usr/bin/env bash
# Runs every libFuzzer target at once, each for SECONDS (default 60) from a scratch copy of its seed
# corpus, with its dictionary where it has one; exits 1 if any finds anything (crash, leak, undefined behaviour, an
# exception other than hype's, a timeout, an allocation above the limit). docs/testing.md, "Fuzzing".
#   usage: tests/fuzz/run_fuzzers.sh BUILD_DIR [SECONDS] [extra libFuzzer flags ...]
# BUILD_DIR is a Clang build configured with -DHYPE_FUZZ=ON that has built the hype_fuzz_* targets
# (tests/fuzz/CMakeLists.txt lists them). What they find is in BUILD_DIR/fuzz-run/<target>/artifacts/, their logs beside.
set -euo pipefail
if [ $# -lt 1 ]; then
  sed -n '2,7p' "$0" >&2
  exit 2
fi
build=$(cd "$1" && pwd)
secs=${2:-60}
shift $(( $# >= 2 ? 2 : 1 ))
here=$(cd "$(dirname "$0")" && pwd)
work=$build/fuzz-run
rm -rf "$work"
pids=()
targets=(commonroad safetensors split options score solution planner_case)
for t in "${targets[@]}"; do
  exe=$build/tests/fuzz/hype_fuzz_$t
  [ -x "$exe" ] || { echo "run_fuzzers: $exe is not built" >&2; exit 2; }
  mkdir -p "$work/$t/corpus" "$work/$t/artifacts"
  cp "$here/corpus/$t/"* "$work/$t/corpus/"
  dict=()
  [ -f "$here/$t.dict" ] && dict=(-dict="$here/$t.dict")
  "$exe" "$work/$t/corpus" "${dict[@]}" -max_total_time="$secs" -timeout=10 -malloc_limit_mb=200 \
    -rss_limit_mb=2048 -max_len=65536 -artifact_prefix="$work/$t/artifacts/" -print_final_stats=1 "$@" \
    > "$work/$t/log" 2>&1 &
  pids+=($!)
done
rc=0
for i in "${!pids[@]}"; do wait "${pids[$i]}" || rc=1; done
for t in "${targets[@]}"; do
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/$t/log")
  echo "hype_fuzz_$t: ${runs:-?} inputs in $secs s"
  if [ -n "$(ls -A "$work/$t/artifacts")" ]; then
    rc=1
    echo "hype_fuzz_$t found: $(ls "$work/$t/artifacts")" >&2
    grep -m 20 -E "ERROR|SUMMARY|terminate|#[0-9]+ 0x" "$work/$t/log" >&2 || true
  fi
done
exit $rc
