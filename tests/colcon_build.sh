#!/usr/bin/env bash
# colcon test (issue 6): builds the suite's ROS 2 packages the way a Jazzy workspace does —
# colcon with colcon-ros-cargo, which runs cargo-ament-build per package.xml — in a fresh
# workspace outside the tree, and checks the install tree: each executable under
# lib/<package>/ where `ros2 run <package> <executable>` looks, the ament index marker, the
# package.xml, and that the installed program runs; then the interface package msgs/ with its
# ament_cmake and rosidl from the same environment (the ros-jazzy-* wheels), and that rclpy loads
# its generated types and typesupport from the install tree.
# Ends with "colcon: N passed, N failed".
set -uo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
packages=(joint_servo kinematic_controller trajectory_generator manipulability_monitor send_goal plot_run bag_recorder)
# colcon, its verbs and cargo-ament-build come from the tests' pinned environment, never from
# whatever the machine has.
. "$here/tests/python_env.sh" || exit 2
for tool in colcon cargo-ament-build; do
  [ "$(command -v $tool)" = "$VIRTUAL_ENV/bin/$tool" ] || { echo "error: $tool is not in $VIRTUAL_ENV (tests/requirements.txt)" >&2; exit 2; }
done
ws=$(mktemp -d)
trap 'rm -rf "$ws"' EXIT
pass=0 fail=0
check() {  # check NAME COMMAND...
  local name="$1"; shift
  if "$@" >/dev/null 2>&1; then echo "PASS $name"; pass=$((pass + 1)); else echo "FAIL $name"; fail=$((fail + 1)); fi
}
found=$(cd "$ws" && colcon list --base-paths "$here" --names-only 2>/dev/null | sort | tr '\n' ' ')
check "colcon finds the packages and the interface package: $found" test "$found" = "$(printf '%s\n' "${packages[@]}" manipulator_msgs | sort | tr '\n' ' ')"
start=$(date +%s)
# colcon gives every package its own build folder, which cargo-ament-build uses as the target
# folder: the same dependencies would compile seven times. The seven folders point at the
# repository's own target folder, where the test command's release build already compiled them
# (docs/running.md gives the release build: a debug controller cannot keep 1 kHz).
mkdir -p "$ws/build"
for p in "${packages[@]}"; do ln -s "$here/target" "$ws/build/$p"; done
(cd "$ws" && colcon build --base-paths "$here" --packages-skip manipulator_msgs --executor sequential \
  --cargo-args --release >"$ws/build.log" 2>&1)
rc=$?
check "colcon build of ${#packages[@]} packages exits 0 ($(( $(date +%s) - start )) s)" test "$rc" -eq 0
[ "$rc" -eq 0 ] || tail -30 "$ws/build.log"
# The interface package, as a Jazzy workspace builds it: ament_cmake, rosidl and the typesupports
# found on AMENT_PREFIX_PATH (here the environment's prefix, where the wheels install them).
. "$here/tests/wheel_exports.sh" || exit 2
start=$(date +%s)
(cd "$ws" && AMENT_PREFIX_PATH="$VIRTUAL_ENV" CMAKE_PREFIX_PATH="$VIRTUAL_ENV" colcon build --base-paths "$here" \
  --packages-select manipulator_msgs --cmake-args -DPython3_EXECUTABLE="$VIRTUAL_ENV/bin/python3" -DBUILD_TESTING=OFF \
  >"$ws/build_msgs.log" 2>&1)
rc=$?
check "colcon build of the interface package manipulator_msgs exits 0 ($(( $(date +%s) - start )) s)" test "$rc" -eq 0
[ "$rc" -eq 0 ] || tail -30 "$ws/build_msgs.log"
# What `ros2 run` does: find the package prefix on AMENT_PREFIX_PATH by its ament index marker,
# then run <prefix>/lib/<package>/<executable>.
set +u  # colcon's setup.sh reads unset variables
. "$ws/install/setup.sh"
set -u
for p in "${packages[@]}"; do
  prefix=""
  IFS=: read -ra prefixes <<<"${AMENT_PREFIX_PATH:-}"
  for d in "${prefixes[@]}"; do [ -f "$d/share/ament_index/resource_index/packages/$p" ] && prefix="$d" && break; done
  check "$p: ament index marker on AMENT_PREFIX_PATH" test -n "$prefix"
  check "$p: executable lib/$p/$p" test -x "$prefix/lib/$p/$p"
  check "$p: share/$p/package.xml" grep -q "<name>$p</name>" "$prefix/share/$p/package.xml"
done
# The interface package's install tree, as rclpy on a sourced workspace uses it: the ament index
# lists its interfaces, and rclpy imports the generated types and loads their typesupport.
msgs_prefix="$ws/install/manipulator_msgs"
check "manipulator_msgs: ament index lists action/MoveTo.action" \
  grep -q "action/MoveTo.action" "$msgs_prefix/share/ament_index/resource_index/rosidl_interfaces/manipulator_msgs"
check "manipulator_msgs: rclpy imports MoveTo, GoalStatus, NodeStatus, CartesianReference and loads their typesupport" \
  env AMENT_PREFIX_PATH="$AMENT_PREFIX_PATH:$VIRTUAL_ENV" python3 -c "
from rclpy.type_support import check_for_type_support as c
from manipulator_msgs.action import MoveTo
from manipulator_msgs.msg import GoalStatus, NodeStatus, CartesianReference
for t in (MoveTo, GoalStatus, NodeStatus, CartesianReference): c(t)
assert MoveTo.Result.CANCELED == GoalStatus.CANCELED == 6"
# The installed programs run: plot_run answers --help; a node refuses a bad ROS_DOMAIN_ID with exit 2.
check "installed plot_run --help" "$ws/install/plot_run/lib/plot_run/plot_run" --help
out=$(ROS_DOMAIN_ID=999 "$ws/install/joint_servo/lib/joint_servo/joint_servo" 2>&1); rc=$?
check "installed joint_servo starts and names a bad ROS_DOMAIN_ID (exit $rc)" test "$rc" -eq 2 -a -n "$(echo "$out" | grep ROS_DOMAIN_ID)"
echo "colcon: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
