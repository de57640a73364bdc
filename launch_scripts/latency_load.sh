#!/usr/bin/env bash
# The latency benchmark (tests/latency.rs) under a CPU load of LOAD busy processes (default 2,
# one per core of the CI machine), with the nodes' real-time settings off and on by turns
# (off, on, off, on, ...), so the machine's noise falls on both: the chain's p99 and every
# node's missed cycles with and without SCHED_FIFO + mlockall, in one run.
#   bash launch_scripts/latency_load.sh [SECONDS per run, 30] [ROUNDS, 2] [LOAD, 2]
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-30}" rounds="${2:-2}" load="${3:-2}"
cargo build --release --quiet --workspace --all-targets
bench=$(ls -t target/release/deps/latency-* | grep -v '\.d$' | head -1)
out=$(mktemp)
trap 'rm -f "$out"' EXIT
for r in $(seq "$rounds"); do
  for side in off on; do
    rt=(); [ "$side" = on ] && rt=(--realtime)
    echo "round $r, real-time settings $side, $load busy processes:"
    "$bench" --seconds "$secs" --load "$load" "${rt[@]}" | tee /dev/stderr | grep -E "generator -> controller|cycles missed" | sed "s/^/$side /" >>"$out" 2>/dev/null
  done
done 2>&1
median() { sort -n | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }
for side in off on; do
  field() { awk -v s="$side" -v k="$1" '$1 == s && /generator/ { for (i = 1; i <= NF; i++) if ($i == k) print $(i+1) }' "$out"; }
  echo "real-time $side ($rounds runs): median p50 $(field p50 | median) ms, median p99 $(field p99 | median) ms, median max $(field max | median) ms"
  for n in joint_servo kinematic_controller trajectory_generator manipulability_monitor; do
    echo "  $n missed (%): $(awk -v s="$side" -v n="$n:" '$1 == s && $2 == n { gsub(/[()]/, "", $8); printf "%s ", $8 }' "$out")"
  done
done
