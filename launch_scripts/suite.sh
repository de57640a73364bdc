#!/usr/bin/env bash
# Starts the whole suite for CONFIG.yaml as four separate processes in the foreground and stops
# them all on Ctrl-C or SIGTERM. Extra arguments go to every node's --ros-args.
#   launch_scripts/suite.sh [--secure KEYSTORE] config/planar3r.yaml [-p name:=value ...]
# --secure: SROS2 with the keystore of launch_scripts/keystore.sh, enforced (each node in its own
# enclave, its fully qualified name); EXPERIMENTAL, see docs/security.md.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
if [ "${1:-}" = "--secure" ]; then
  keystore="${2:?--secure needs a keystore directory (launch_scripts/keystore.sh DIR makes one)}"
  [ -d "$keystore/enclaves" ] || { echo "error: '$keystore' is not a keystore (no enclaves/)" >&2; exit 2; }
  export ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce ROS_SECURITY_KEYSTORE="$(cd "$keystore" && pwd)"
  shift 2
fi
config="${1:?usage: suite.sh [--secure KEYSTORE] CONFIG.yaml [ros-args...]}"
shift
[ -f "$config" ] || { echo "error: no parameter file '$config'" >&2; exit 2; }
bin="${SUITE_BIN:-$here/target/release}"  # SUITE_BIN: another build's binaries
nodes=(joint_servo kinematic_controller trajectory_generator manipulability_monitor)
for n in "${nodes[@]}" send_goal; do
  if [ ! -x "$bin/$n" ]; then
    (cd "$here" && cargo build --release --quiet -p joint_servo -p kinematic_controller -p trajectory_generator -p manipulability_monitor -p send_goal) || exit 2
    break
  fi
done
pids=()
stop() {
  trap - INT TERM EXIT
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap 'stop; exit 0' INT TERM
trap stop EXIT
# SUITE_AS_LIMIT_MB: each node under that address-space limit (ulimit -v), so that a runaway
# allocation fails that node alone, not the machine (tests/flood_peer.py).
for n in "${nodes[@]}"; do
  if [ -n "${SUITE_AS_LIMIT_MB:-}" ]; then
    (ulimit -v $((SUITE_AS_LIMIT_MB * 1024)) && exec "$bin/$n" --ros-args --params-file "$config" "$@") &
  else
    "$bin/$n" --ros-args --params-file "$config" "$@" &
  fi
  pids+=($!)
done
# If any node dies, stop the rest and report it.
set +e
wait -n "${pids[@]}"
rc=$?
echo "suite.sh: a node exited (status $rc); stopping the suite" >&2
exit "$rc"
