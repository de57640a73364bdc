#!/usr/bin/env bash
# The main job on the embedded default (planar 3R, simulated plant): starts the four-process
# suite, sends the seed's obstacle goal (seed 000 §5.2) with the null-space task and then without
# it, prints each outcome judged from the recorded joint states (exit 1 when the null-space run
# does not clear the obstacle or the other does not cross it, within 2 and 1 mm of the line),
# and stops. Builds what it runs.
# `--figures DIR` also draws each run (plot_run) into DIR/<scenario>/.
set -uo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
cd "$here"
cargo build --release --quiet -p joint_servo -p kinematic_controller -p trajectory_generator -p manipulability_monitor -p send_goal -p manipulator_core --bin seed_examples -p plot_run || exit 2
figures=""
if [ "${1:-}" = "--figures" ]; then figures="${2:?--figures needs a folder}"; fi
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
rc=0
for s in seed_obstacle_nullspace seed_obstacle_minnorm; do
  expect=clear; [ "$s" = seed_obstacle_minnorm ] && expect=cross
  echo "$s: the tip goes down x = 1.685 from q = [20, 30, 20] deg past the obstacle [0.5,1]x[-1,0] (ROS_DOMAIN_ID $ROS_DOMAIN_ID)"
  fig=()
  [ -n "$figures" ] && fig=(--figures "$figures/$s")
  if bash launch_scripts/scenario.sh "$s" --record "$tmp/$s.csv" "${fig[@]}" | sed 's/^/  /'; then
    ./target/release/seed_examples --judge-obstacle "$tmp/$s.csv" --expect "$expect" || rc=1
  else
    echo "  goal not reached"; rc=1
  fi
done
exit $rc
