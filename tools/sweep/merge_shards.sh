#!/usr/bin/env bash
# Merges the per-shard outputs of a hype_simulate sweep and prints the set's summary.
#
#   tools/sweep/merge_shards.sh OUT_DIR
#
# OUT_DIR holds shard-<i>.csv (and optionally shard-<i>.jsonl) written by
#   hype_simulate ... --shard <i>/<n> --csv OUT_DIR/shard-<i>.csv [--jsonl OUT_DIR/shard-<i>.jsonl]
# It writes OUT_DIR/episodes.csv (one header, then every shard's rows, in shard order) and
# OUT_DIR/episodes.jsonl, and prints per traffic mode, site and method: the episodes, the failed ones, the
# mean nuPlan-style score (a failed episode scores 0, as in hype_simulate's CSV) and the share of episodes
# with an at-fault collision. Exit code 1 if no shard file is there or the shards' headers differ.
set -euo pipefail
out="${1:?usage: merge_shards.sh OUT_DIR}"
shopt -s nullglob
csvs=("$out"/shard-*.csv)
if [ ${#csvs[@]} -eq 0 ]; then
  echo "merge_shards: no shard-*.csv in $out" >&2
  exit 1
fi
# Shard order (shard-2 before shard-10).
mapfile -t csvs < <(printf '%s\n' "${csvs[@]}" | sort -V)
header=$(head -n 1 "${csvs[0]}")
for f in "${csvs[@]}"; do
  if [ "$(head -n 1 "$f")" != "$header" ]; then
    echo "merge_shards: $f has another header than ${csvs[0]}" >&2
    exit 1
  fi
done
{
  echo "$header"
  for f in "${csvs[@]}"; do tail -n +2 "$f"; done
} > "$out/episodes.csv"
jsonls=("$out"/shard-*.jsonl)
if [ ${#jsonls[@]} -gt 0 ]; then
  mapfile -t jsonls < <(printf '%s\n' "${jsonls[@]}" | sort -V)
  cat "${jsonls[@]}" > "$out/episodes.jsonl"
fi
echo "merge_shards: ${#csvs[@]} shards, $(($(wc -l < "$out/episodes.csv") - 1)) rows -> $out/episodes.csv"
# The columns by name (the header is hype_simulate's). The error text is the last column and quoted, so
# the numeric columns before it never hold a comma.
awk -F, -v OFS=' ' '
  NR == 1 { for (i = 1; i <= NF; ++i) col[$i] = i; next }
  {
    key = $col["mode"] SUBSEP $col["site"] SUBSEP $col["method"]
    all = $col["mode"] SUBSEP "overall" SUBSEP $col["method"]
    for (k in pair) delete pair[k]
    pair[key] = 1; pair[all] = 1
    for (k in pair) {
      n[k]++; failed[k] += $col["failed"]; score[k] += $col["score"]; fault[k] += $col["at_fault_collision"]
    }
  }
  END {
    printf "%-4s %-12s %-20s %6s %6s %7s %8s\n", "mode", "site", "method", "eps", "fail", "score", "atfault"
    for (k in n) {
      split(k, p, SUBSEP)
      printf "%-4s %-12s %-20s %6d %6d %7.3f %8.3f\n", p[1], p[2], p[3], n[k], failed[k], score[k] / n[k], fault[k] / n[k]
    }
  }' "$out/episodes.csv" | { read -r head; echo "$head"; sort; }
