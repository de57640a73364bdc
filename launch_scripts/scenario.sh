#!/usr/bin/env bash
# Runs one scenario: starts the suite with config/scenarios/NAME.yaml, sends the scenario's
# goal, waits for its end, optionally records t, q, qdot, the tip pose and w to CSV, stops the
# suite, and exits 0 only if the goal was reached.
#   launch_scripts/scenario.sh seed_obstacle_nullspace [--record out.csv]
set -uo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
name="${1:?usage: scenario.sh NAME [--record FILE.csv]}"
shift
config="$here/config/scenarios/$name.yaml"
[ -f "$config" ] || { echo "error: no scenario '$name' (looked for $config)" >&2; exit 2; }
extra=()
if [ "${1:-}" = "--record" ]; then
  extra=(--record "${2:?--record needs a file name}")
fi
(cd "$here" && cargo build --release --quiet -p joint_servo -p kinematic_controller -p trajectory_generator -p manipulability_monitor -p send_goal) || exit 2
"$here/launch_scripts/suite.sh" "$config" 2>"${SCENARIO_LOG:-/dev/null}" &
suite=$!
trap 'kill -TERM $suite 2>/dev/null; wait $suite 2>/dev/null' EXIT
sleep "${SCENARIO_SETTLE:-1.0}"  # let the servo publish its initial state
"$here/target/release/send_goal" scenario --quiet "${extra[@]}" --ros-args --params-file "$config"
