#!/usr/bin/env bash
# The latency benchmark (tests/latency.rs) on two builds side by side in one run, alternating
# A, B, A, B, ... so the machine's noise falls on both: a before/after comparison of a change.
#   bash launch_scripts/latency_ab.sh BIN_DIR_A BIN_DIR_B [SECONDS per run, 30] [ROUNDS, 3]
# BIN_DIR_* are target/release folders holding the suite's binaries (joint_servo, ...,
# send_goal). Prints each run's chain latency line and the medians of p50 and p99 per build.
set -euo pipefail
cd "$(dirname "$0")/.."
a="${1:?BIN_DIR_A}" b="${2:?BIN_DIR_B}" secs="${3:-30}" rounds="${4:-3}"
cargo build --release --quiet -p suite_tests --benches
bench=$(ls -t target/release/deps/latency-* | grep -v '\.d$' | head -1)
out=$(mktemp)
trap 'rm -f "$out"' EXIT
for r in $(seq "$rounds"); do
  for side in A B; do
    dir=$a; [ "$side" = B ] && dir=$b
    line=$(SUITE_BIN_DIR="$dir" "$bench" --seconds "$secs" | grep "generator -> controller")
    echo "round $r $side: $line"
    echo "$side $line" >>"$out"
  done
done
median() { sort -n | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }
for side in A B; do
  field() { awk -v s="$side" -v k="$1" '$1 == s { for (i = 1; i <= NF; i++) if ($i == k) print $(i+1) }' "$out"; }
  echo "$side ($rounds runs): median p50 $(field p50 | median) ms, median p99 $(field p99 | median) ms"
done
