#!/usr/bin/env bash
# A longer fuzzing campaign (docs/testing.md, "Fuzzing"): every libFuzzer target in turn, each for its
# share of HOURS with JOBS parallel jobs, from a scratch copy of its committed seeds; then what it found
# that adds coverage is merged, minimized, into the committed corpus (tests/fuzz/corpus/<target>/, files
# named by their SHA-1 as libFuzzer names them). Exits 1 if any target found a crash, leak, undefined
# behaviour, timeout or large allocation: the inputs are then in BUILD_DIR/fuzz-campaign/<target>/artifacts/
# and are not merged.
#   usage: tests/fuzz/campaign.sh BUILD_DIR HOURS [JOBS]     (e.g. tests/fuzz/campaign.sh build-clang 1 2)
# MAX_NEW (default 40) and MAX_NEW_KB (512) bound what one run adds to a target's committed corpus.
# BUILD_DIR is a Clang build configured with -DHYPE_FUZZ=ON that has built every hype_fuzz_* target.
# The summary (inputs tried per target, corpus sizes before and after) is printed and kept in
# BUILD_DIR/fuzz-campaign/summary.txt.
set -euo pipefail
if [ $# -lt 2 ]; then
  sed -n '2,12p' "$0" >&2
  exit 2
fi
build=$(cd "$1" && pwd)
hours=$2
jobs=${3:-1}
here=$(cd "$(dirname "$0")" && pwd)
targets=(commonroad safetensors split options score solution planner_case)
secs=$(awk -v h="$hours" -v n="${#targets[@]}" 'BEGIN { s = int(h * 3600 / n); print (s < 1 ? 1 : s) }')
work=$build/fuzz-campaign
rm -rf "$work"
mkdir -p "$work"
rc=0
for t in "${targets[@]}"; do
  exe=$build/tests/fuzz/hype_fuzz_$t
  [ -x "$exe" ] || { echo "campaign: $exe is not built" >&2; exit 2; }
  mkdir -p "$work/$t/corpus" "$work/$t/artifacts" "$work/$t/merged"
  cp "$here/corpus/$t/"* "$work/$t/corpus/"
  dict=()
  [ -f "$here/$t.dict" ] && dict=(-dict="$here/$t.dict")
  before=$(ls "$here/corpus/$t" | wc -l)
  # -jobs runs JOBS fuzzing processes, each until the time is up; their logs are fuzz-<n>.log in $work/$t.
  (cd "$work/$t" && "$exe" "$work/$t/corpus" "${dict[@]}" -jobs="$jobs" -workers="$jobs" -max_total_time="$secs" -timeout=10 \
     -malloc_limit_mb=200 -rss_limit_mb=2048 -max_len=65536 -artifact_prefix="$work/$t/artifacts/" -print_final_stats=1 \
     > "$work/$t/log" 2>&1) || true
  runs=$(cat "$work/$t"/fuzz-*.log 2>/dev/null | sed -n 's/^stat::number_of_executed_units: *//p' | awk '{ s += $1 } END { print s + 0 }')
  if [ -n "$(ls -A "$work/$t/artifacts")" ]; then
    rc=1
    echo "campaign: hype_fuzz_$t found: $(ls "$work/$t/artifacts")" | tee -a "$work/summary.txt" >&2
    grep -h -m 20 -E "ERROR|SUMMARY|runtime error|terminate" "$work/$t"/fuzz-*.log >&2 || true
  fi
  # The merge starts from the committed seeds and adds, of what this run found, the fewest inputs that
  # cover more (libFuzzer names them by their SHA-1). Of those, the smallest go into the committed
  # corpus, at most MAX_NEW files and MAX_NEW_KB kB per target (the repository and CI's run of every
  # seed stay small); the rest stay in $work/$t/merged.
  cp "$here/corpus/$t/"* "$work/$t/merged/"
  "$exe" -merge=1 "$work/$t/merged" "$work/$t/corpus" -max_len=65536 -timeout=10 -rss_limit_mb=2048 \
    > "$work/$t/merge.log" 2>&1 || { echo "campaign: the merge of $t failed ($work/$t/merge.log)" >&2; rc=1; continue; }
  added=0
  kb=0
  while read -r bytes f; do
    [ -e "$here/corpus/$t/$(basename "$f")" ] && continue
    [ $added -ge "${MAX_NEW:-40}" ] || [ $((kb + bytes / 1024)) -gt "${MAX_NEW_KB:-512}" ] && break
    cp "$f" "$here/corpus/$t/"
    added=$((added + 1))
    kb=$((kb + bytes / 1024))
  done < <(find "$work/$t/merged" -type f -printf '%s %p\n' | sort -n)
  after=$(ls "$here/corpus/$t" | wc -l)
  echo "hype_fuzz_$t: $runs inputs in $secs s x $jobs jobs; corpus $before -> $after files" | tee -a "$work/summary.txt"
done
exit $rc
