# Sourced (after tests/python_env.sh) by what builds msgs/ with rosidl: the ros-jazzy-* wheels'
# CMake exports name the include folders of the machine that built the wheels
# (/opt/python/cp311-cp311/...), which CMake refuses as missing; they are pointed at this
# environment's Python and numpy headers. Idempotent.
[ -n "${VIRTUAL_ENV:-}" ] || { echo "error: source tests/python_env.sh first" >&2; return 2; }
wheel_py_inc=$(python3 -c "import sysconfig; print(sysconfig.get_paths()['include'])")
wheel_np_inc=$(python3 -c "import numpy; print(numpy.get_include())")
# (grep finds nothing once patched: not an error.)
{ grep -rl "/opt/python/cp311-cp311" "$VIRTUAL_ENV/share" --include='*.cmake' 2>/dev/null || true; } | xargs -r sed -i \
  -e "s#/opt/python/cp311-cp311/include/python3.11#$wheel_py_inc#g" \
  -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$wheel_np_inc#g"
