#!/usr/bin/env bash
# Pinocchio's C++ kernels (fk, joint Jacobians, RNEA, CRBA) on a URDF, beside the core's
# criterion medians: builds tools/pinocchio_timings.cpp with g++ -O3 against the `pin` wheel of
# the tests' Python environment (its headers and libraries), Debian's Eigen headers
# (libeigen3-dev, installed if missing) and the urdfdom headers wheel (fetched into target/).
# Both time the same configurations (a file the core's `batch` benchmark writes), by turns in
# three rounds; the table gives each kernel's median and the ratio Pinocchio / core.
# Usage: launch_scripts/bench_pinocchio_cpp.sh [robots/panda.urdf] [configurations]
set -euo pipefail
cd "$(dirname "$0")/.."
urdf=${1:-robots/panda.urdf}
batch=${2:-100000}
. tests/python_env.sh
prefix=$(python3 -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/cmeel.prefix
[ -d "$prefix/include/pinocchio" ] || { echo "error: no Pinocchio headers under $prefix (the pin wheel)" >&2; exit 2; }
[ -f /usr/include/eigen3/Eigen/Core ] || apt-get install -y -qq libeigen3-dev >/dev/null \
  || { apt-get update -qq && apt-get install -y -qq libeigen3-dev >/dev/null; }
headers=target/urdfdom-headers
if [ ! -f "$headers/cmeel.prefix/include/urdfdom_headers/urdf_model/model.h" ]; then
  mkdir -p "$headers"
  python3 -m pip download --no-deps -q "cmeel-urdfdom-headers==3.0.0" -d "$headers"
  (cd "$headers" && python3 -m zipfile -e cmeel_urdfdom_headers-*.whl .)
fi
out=target/pinocchio_timings
# The definitions Pinocchio's CMake exports (lib/cmake/pinocchio) for its users.
g++ -O3 -DNDEBUG -std=c++17 \
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
  -DBOOST_FUSION_INVOKE_MAX_ARITY=12 -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION -DPINOCCHIO_WITH_URDFDOM \
  -DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3 -DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0 \
  -DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0 \
  -I"$prefix/include" -I"$headers/cmeel.prefix/include/urdfdom_headers" -I/usr/include/eigen3 \
  tools/pinocchio_timings.cpp -o "$out" \
  -L"$prefix/lib" -lpinocchio_parsers -lpinocchio_default -lurdfdom_model -Wl,-rpath,"$prefix/lib"
robot=$(basename "$urdf" .urdf)
configs=target/bench-configurations-$robot.bin
cargo build --release --quiet -p manipulator_core --bench batch
core=$(ls -t target/release/deps/batch-* | grep -v '\.d$' | head -1)
"$core" "$robot" "$configs" --write "$batch" >/dev/null
rounds=$(mktemp)
trap 'rm -f "$rounds"' EXIT
for r in 1 2 3; do
  "$core" "$robot" "$configs" | sed 's/^/core /' >>"$rounds"
  "$out" "$urdf" "$configs" | sed 's/^/pin /' >>"$rounds"
done
grep -m1 '^pin pinocchio' "$rounds" | cut -d' ' -f2-
echo "$batch configurations of $robot, 3 rounds by turns; medians (ns) and Pinocchio / core:"
median() { sort -n | awk '{ v[NR] = $1 } END { print v[int((NR + 1) / 2)] }'; }
for k in fk jacobians rnea crba forward; do
  c=$(awk -v k="$k" '$1 == "core" && $2 == k { print $3 }' "$rounds" | median)
  p=$(awk -v k="$k" '$1 == "pin" && $2 == k { print $3 }' "$rounds" | median)
  awk -v k="$k" -v c="$c" -v p="$p" 'BEGIN { printf "%-10s core %8.1f  pinocchio %8.1f  x%.2f\n", k, c, p, p / c }'
done
