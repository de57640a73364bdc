#!/usr/bin/env bash
# Participant churn (issue 17): the planar 3R suite, 30 warm-up goals, then N send_goal runs
# (each a DDS participant that joins, sends a joint goal through the action, and leaves); prints
# every node's resident memory after the warm-up and at the end, and fails when a node grew by
# more than CHURN_MAX_GROWTH_KIB (default 1024). tests/run.sh runs it with N=20 (about 2.5 min).
# CHURN_RCLPY=K adds K rclpy (Fast DDS) participants after them, each subscribing to
# /joint_states for 0.5 s and leaving, as `ros2 topic echo` does (the tests' Python environment).
#   bash tests/churn.sh [N=80] [DOMAIN=76]
set -uo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
n_runs="${1:-80}"
export ROS_DOMAIN_ID="${2:-76}"
max_growth="${CHURN_MAX_GROWTH_KIB:-1024}"
bin="${CHURN_BIN:-$here/target/release}"  # CHURN_BIN: another build's binaries, for an A/B
cfg="$here/config/planar3r.yaml"
nodes=(joint_servo kinematic_controller trajectory_generator manipulability_monitor)
[ -n "${CHURN_BIN:-}" ] || (cd "$here" && cargo build --release --quiet -p joint_servo -p kinematic_controller -p trajectory_generator -p manipulability_monitor -p send_goal) || exit 2
pids=()
for n in "${nodes[@]}"; do
  # CHURN_WRAP="heaptrack -o F" CHURN_WRAP_NODE=joint_servo: one node under a profiler.
  wrap=(); [ "$n" = "${CHURN_WRAP_NODE:-}" ] && read -ra wrap <<<"${CHURN_WRAP:-}"
  "${wrap[@]}" "$bin/$n" --ros-args --params-file "$cfg" >"$here/target/churn_$n.$ROS_DOMAIN_ID.log" 2>&1 &
  pids+=($!)
done
# A profiler's wrapper may not pass SIGINT on, so its children get it too.
trap 'pkill -INT -P "$(IFS=,; echo "${pids[*]}")" 2>/dev/null; kill -INT "${pids[@]}" 2>/dev/null; wait' EXIT
sleep 3
rss() { for i in "${!nodes[@]}"; do awk '/VmRSS/{printf "%s ", $2}' "/proc/${pids[$i]}/status"; done; }
goal() {
  local q=(0.3 0.6 0.2); [ $(( $1 % 2 )) = 1 ] && q=(1.0 -0.5 0.8)
  "$bin/send_goal" joints "${q[@]}" --ros-args --params-file "$cfg" >"$here/target/churn_goal.$ROS_DOMAIN_ID.log" 2>&1
}
failed=0
# 30 warm-up goals fill the bounded histories (goal_status keeps its last 1000 answers, about
# 40 a goal), so what grows after them is what does not stop growing.
for i in $(seq 1 30); do goal "$i" || failed=$((failed + 1)); done
sleep 2
before=($(rss))
for i in $(seq 1 "$n_runs"); do goal "$i" || failed=$((failed + 1)); done
n_rclpy="${CHURN_RCLPY:-0}"
[ "$n_rclpy" -gt 0 ] && echo "churn: after $n_runs send_goal: $(rss)KiB (${nodes[*]})"
if [ "$n_rclpy" -gt 0 ]; then
  # shellcheck source=/dev/null
  . "$here/tests/python_env.sh" || exit 2
  for i in $(seq 1 "$n_rclpy"); do
    python3 - <<'PY' || failed=$((failed + 1))
import time, rclpy
from sensor_msgs.msg import JointState
rclpy.init()
node = rclpy.create_node("churn_probe")
got = []
node.create_subscription(JointState, "/joint_states", got.append, 10)
end = time.monotonic() + 0.5
while time.monotonic() < end:
    rclpy.spin_once(node, timeout_sec=0.05)
node.destroy_node()
rclpy.shutdown()
PY
  done
fi
sleep 12  # the last participants' leave is processed
after=($(rss))
ok=1
[ "$failed" = 0 ] || { echo "churn: $failed goals not reached"; ok=0; }
for i in "${!nodes[@]}"; do
  growth=$(( after[i] - before[i] ))
  echo "churn: ${nodes[$i]} ${before[$i]} KiB after the warm-up, ${after[$i]} KiB after $n_runs send_goal and $n_rclpy rclpy participants (${growth} KiB)"
  [ "$growth" -le "$max_growth" ] || ok=0
done
echo "churn: $([ $ok = 1 ] && echo PASS || echo FAIL) (every goal reached, every node grew by at most $max_growth KiB)"
[ $ok = 1 ]
