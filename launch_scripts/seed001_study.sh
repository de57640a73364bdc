#!/usr/bin/env bash
# Seed 001's study through the running suite: the planar 3R with joint limits of ±2.6 rad
# (robots/planar3r_limited.urdf) runs a set of Cartesian xy lines with minimum norm, the
# manipulability gradient (eq. 2.59-2.60), the joint-limit distance (eq. 2.61-2.62) and both;
# then a sweep of the step k0 of eq. 2.59 with the tip held still. Every run is recorded from
# joint_states (send_goal --record); launch_scripts/seed001_study.py judges them with its own
# kinematics, writes the tables (OUT/study.md) and checks the derived stable range of k0 (exit 1
# when a check fails). plot_run draws each line run (arm snapshots, w and the joints against
# their limits) into OUT/<run>/.
#   launch_scripts/seed001_study.sh [OUT]        (default target/seed001_study)
set -uo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
out="${1:-$here/target/seed001_study}"
mkdir -p "$out"
rm -f "$out"/hold_k0_* "$out"/line*.*
config="$here/config/scenarios/planar3r_joint_limits.yaml"
(cd "$here" && cargo build --release --quiet -p joint_servo -p kinematic_controller -p trajectory_generator \
  -p manipulability_monitor -p send_goal -p plot_run) || exit 2
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-173}"

# run NAME MANIPULABILITY_GAIN JOINT_LIMITS_GAIN X Y DURATION: one suite, one pose goal, recorded.
run() {
  local name="$1" km="$2" kj="$3" x="$4" y="$5" duration="$6" overlay="$out/$1.yaml"
  printf 'kinematic_controller:\n  ros__parameters:\n    criterion:\n      manipulability: %s\n      joint_limits: %s\n' \
    "$km" "$kj" > "$overlay"
  "$here/launch_scripts/suite.sh" "$config" --params-file "$overlay" 2>"$out/$name.log" &
  local suite=$!
  sleep 1.5  # the servo's first joint_states
  (cd "$here" && ./target/release/send_goal pose "$x" "$y" 0 --duration "$duration" --timeout 30 --quiet \
    --record "$out/$name.csv" --ros-args --params-file "$config" > "$out/$name.out" 2>>"$out/$name.log")
  echo "$?" >> "$out/$name.out"
  kill -TERM "$suite" 2>/dev/null
  wait "$suite" 2>/dev/null
  printf '%-24s %s\n' "$name" "$(head -1 "$out/$name.out")"
}

# The lines, from the start q = (20°, 30°, 20°), tip (1.685, 1.390): A past the base, where the
# fold needs q2 beyond its limit unless q3 takes a share; B folding inwards; C stretching out.
lines=("A -1.587 -0.435" "B 0.3 0.9" "C 2.0 -0.8")
criteria=("minnorm 0 0" "manipulability 20 0" "joint_limits 0 800" "both 20 800")
for l in "${lines[@]}"; do
  read -r lname x y <<< "$l"
  for c in "${criteria[@]}"; do
    read -r cname km kj <<< "$c"
    run "line${lname}_$cname" "$km" "$kj" "$x" "$y" 0
  done
done
# The k0 sweep: the tip held at the start for 2 s, the joint-limit criterion alone.
for k0 in 10 100 800 5000 20000 40000 60000 100000 200000; do
  run "hold_k0_$k0" 0 "$k0" 1.685086 1.389972 2
done

. "$here/tests/python_env.sh" >/dev/null || exit 2
python3 "$here/launch_scripts/seed001_study.py" "$out" "$here/robots/planar3r_limited.urdf"
rc=$?
for f in "$out"/line*.csv; do
  n="$(basename "$f" .csv)"
  "$here/target/release/plot_run" "$f" --robot planar3r --urdf "$here/robots/planar3r_limited.urdf" \
    --task planar_position --title "$n" --out "$out/$n" > /dev/null || rc=2
done
exit $rc
