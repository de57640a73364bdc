# Sourced after tests/python_env.sh: builds the interface package msgs/ (manipulator_msgs) the way
# a Jazzy workspace does — ament_cmake and rosidl_default_generators, here from the ros-jazzy-*
# wheels and PyPI's cmake of tests/requirements.txt — into target/msgs-ws/install (again only when
# msgs/ or the requirements change), and exports what a sourced Jazzy install would, so rclpy
# imports the generated `manipulator_msgs.msg` / `.action` types and Fast DDS finds their
# typesupport. A comment or field that rosidl's generators cannot take fails here, in the C build.
msgs_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
msgs_ws="$msgs_root/target/msgs-ws"
msgs_stamp="$msgs_ws/.inputs.sha256"
[ -n "${VIRTUAL_ENV:-}" ] || { echo "error: source tests/python_env.sh before tests/msgs_env.sh" >&2; return 2; }
msgs_inputs=$(cd "$msgs_root" && cat msgs/CMakeLists.txt msgs/package.xml msgs/msg/*.msg msgs/action/*.action tests/requirements.txt tests/msgs_env.sh tests/wheel_exports.sh | sha256sum)
if [ ! -d "$msgs_ws/install/lib" ] || [ "$msgs_inputs" != "$(cat "$msgs_stamp" 2>/dev/null)" ]; then
  echo "msgs_env: building msgs/ with rosidl into $msgs_ws/install" >&2
  rm -rf "$msgs_ws" && mkdir -p "$msgs_ws/build"
  . "$msgs_root/tests/wheel_exports.sh" || return 2
  if ! (cd "$msgs_ws/build" && AMENT_PREFIX_PATH="$VIRTUAL_ENV" CMAKE_PREFIX_PATH="$VIRTUAL_ENV" \
        cmake "$msgs_root/msgs" -DCMAKE_INSTALL_PREFIX="$msgs_ws/install" -DPython3_EXECUTABLE="$VIRTUAL_ENV/bin/python3" \
          -DBUILD_TESTING=OFF -Wno-dev >"$msgs_ws/build.log" 2>&1 \
        && make -j2 install >>"$msgs_ws/build.log" 2>&1); then
    grep -i -B2 -A6 "error" "$msgs_ws/build.log" | head -40 >&2
    echo "error: msgs/ did not build with rosidl (log: $msgs_ws/build.log)" >&2
    return 2
  fi
  echo "$msgs_inputs" >"$msgs_stamp"
fi
# What `source install/setup.bash` of a Jazzy workspace sets.
export AMENT_PREFIX_PATH="$msgs_ws/install:$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export LD_LIBRARY_PATH="$msgs_ws/install/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export PYTHONPATH="$(echo "$msgs_ws"/install/lib/python3*/site-packages)"
