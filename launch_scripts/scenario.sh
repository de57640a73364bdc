#!/usr/bin/env bash
# Runs one scenario: starts the suite with config/scenarios/NAME.yaml, sends the scenario's
# goal, waits for its end, optionally records t, q, qdot, the tip pose and w to CSV and draws the
# figures of the run (plot_run: arm snapshots with the obstacle of the seed's obstacle scenarios,
# velocity ellipses, measures, joints against limits, tip error; SVG and PNG), stops the suite,
# and exits 0 only if the goal was reached.
#   launch_scripts/scenario.sh seed_obstacle_nullspace [--record out.csv] [--figures DIR] [--secure KEYSTORE]
# --secure: the suite secured as `suite.sh --secure`, send_goal in the /operator enclave.
set -uo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
name="${1:?usage: scenario.sh NAME [--record FILE.csv] [--figures DIR]}"
shift
config="$here/config/scenarios/$name.yaml"
[ -f "$config" ] || { echo "error: no scenario '$name' (looked for $config)" >&2; exit 2; }
record="" figures="" secure=()
while [ $# -gt 0 ]; do
  case "$1" in
    --record) record="${2:?--record needs a file name}"; shift 2 ;;
    --figures) figures="${2:?--figures needs a folder}"; shift 2 ;;
    --secure) secure=(--secure "${2:?--secure needs a keystore directory}"); shift 2 ;;
    *) echo "error: unknown option '$1'" >&2; exit 2 ;;
  esac
done
tmp_record=""
if [ -n "$figures" ] && [ -z "$record" ]; then
  tmp_record="$(mktemp --suffix=.csv)"
  record="$tmp_record"
fi
extra=()
[ -n "$record" ] && extra=(--record "$record")
(cd "$here" && cargo build --release --quiet -p joint_servo -p kinematic_controller -p trajectory_generator -p manipulability_monitor -p send_goal -p plot_run) || exit 2
operator=()
if [ ${#secure[@]} -gt 0 ]; then
  [ -d "${secure[1]}/enclaves/operator" ] || { echo "error: '${secure[1]}' has no /operator enclave" >&2; exit 2; }
  export ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce ROS_SECURITY_KEYSTORE="$(cd "${secure[1]}" && pwd)"
  operator=(--enclave /operator)
fi
"$here/launch_scripts/suite.sh" "${secure[@]}" "$config" 2>"${SCENARIO_LOG:-/dev/null}" &
suite=$!
trap 'kill -TERM $suite 2>/dev/null; wait $suite 2>/dev/null; [ -z "$tmp_record" ] || rm -f "$tmp_record"' EXIT
sleep "${SCENARIO_SETTLE:-1.0}"  # let the servo publish its initial state
"$here/target/release/send_goal" scenario --quiet "${extra[@]}" --ros-args --params-file "$config" "${operator[@]}"
rc=$?
if [ -n "$figures" ] && [ -s "$record" ]; then
  robot=$(sed -n 's/^ *robot: *\([a-z0-9_]*\).*/\1/p' "$config" | head -1)
  task=$(sed -n 's/^ *task: *\([a-z_]*\).*/\1/p' "$config" | head -1)
  obstacle=()
  case "$name" in seed_obstacle_*) obstacle=(--obstacle 0.5,1,-1,0) ;; esac  # seed 000 §5.2
  "$here/target/release/plot_run" "$record" --robot "${robot:-planar3r}" --task "${task:-pose}" "${obstacle[@]}" --title "$name" --out "$figures" || rc=2
fi
exit $rc
