#!/usr/bin/env bash
# The project's test command, for a fresh machine with only Rust and Python: creates the tests'
# own virtual environment (target/test-venv, exactly tests/requirements.txt: cyclonedds, numpy,
# pin = Pinocchio, rosbags, colcon with colcon-ros-cargo and its cargo-ament-build wheel, rclpy
# of Jazzy with ament_cmake, rosidl and cmake; from PyPI), checks formatting and lints and that vendor/ is its releases plus
# their patch series (vendor/patches.sh), builds
# the release binaries the end-to-end tests start, runs every cargo test of the workspace and the
# vendored RustDDS fixes' unit tests, the
# Cyclone DDS foreign-peer and fuzz tests, the secured Fast DDS peer (Debian libfastrtps-dev), the
# rclpy (Jazzy, Fast DDS) peer test with msgs/ built
# by rosidl (tests/msgs_env.sh), the sim-time and cold-start graph tests with rclpy, a short
# participant churn and a three-arm fleet, and the colcon build test, and ends with one "N passed, N failed,
# N reruns" line over all of them (a rerun: a real-time test repeated once because it failed
# while its own probe saw a machine pause of at least 25 ms; each is listed before that line with
# its first failure, and more than one rerun fails the command).
set -uo pipefail
cd "$(dirname "$0")/.."
log=$(mktemp) times=$(mktemp)
trap 'rm -f "$log" "$times"' EXIT
# Each stage's wall time, printed before the closing line (docs/testing.md keeps the figures).
lap_start=$SECONDS
lap() { echo "time: $1 $((SECONDS - lap_start)) s" >> "$times"; lap_start=$SECONDS; }
. tests/python_env.sh || exit 2
lap "test environment"
python3 -c "import cyclonedds, numpy, pinocchio, rosbags, rclpy" || { echo "error: cannot import cyclonedds/numpy/pinocchio/rosbags/rclpy from $VIRTUAL_ENV" >&2; exit 2; }
# plot_run's text needs a TrueType font (its tests draw figures); Debian's DejaVu if missing.
font=/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf
[ -f "$font" ] || { apt-get install -y -qq fonts-dejavu-core >/dev/null 2>&1 || { apt-get update -qq && apt-get install -y -qq fonts-dejavu-core >/dev/null; }; }
[ -f "$font" ] || { echo "error: no $font after installing fonts-dejavu-core" >&2; exit 2; }
# DDS Security (SROS2) links OpenSSL through the openssl crate: Debian's libssl-dev if missing.
pkg-config --exists openssl 2>/dev/null || { apt-get install -y -qq libssl-dev pkg-config >/dev/null 2>&1 || { apt-get update -qq && apt-get install -y -qq libssl-dev pkg-config >/dev/null; }; }
pkg-config --exists openssl || { echo "error: no OpenSSL development files (pkg-config openssl) after installing libssl-dev" >&2; exit 2; }
# The secured Fast DDS peer (tests/fastdds_peer.py) builds against Debian's Fast DDS, which has
# DDS Security; g++ from build-essential if missing.
{ [ -f /usr/include/fastdds/dds/domain/DomainParticipant.hpp ] && command -v g++ >/dev/null; } || { apt-get install -y -qq libfastrtps-dev g++ >/dev/null 2>&1 || { apt-get update -qq && apt-get install -y -qq libfastrtps-dev g++ >/dev/null; }; }
[ -f /usr/include/fastdds/dds/domain/DomainParticipant.hpp ] || { echo "error: no Fast DDS headers after installing libfastrtps-dev" >&2; exit 2; }
command -v openssl >/dev/null || { echo "error: the openssl command (tests/e2e/security.rs makes its keystores with launch_scripts/keystore.sh) is missing" >&2; exit 2; }
# Formatting and lints first (CI's rules: rustfmt.toml, clippy with warnings as errors).
lint_pass=0 lint_fail=0
if cargo fmt --all --check >/dev/null; then lint_pass=$((lint_pass + 1)); else echo "FAIL cargo fmt --all --check (run cargo fmt --all)"; lint_fail=$((lint_fail + 1)); fi
if cargo clippy --quiet --workspace --all-targets -- -D warnings; then lint_pass=$((lint_pass + 1)); else echo "FAIL cargo clippy --workspace --all-targets -- -D warnings"; lint_fail=$((lint_fail + 1)); fi
echo "lint: $lint_pass passed, $lint_fail failed" | tee -a "$log"
# vendor/<crate> is exactly its crates.io release plus vendor/patches/<crate> (vendor/README.md).
bash vendor/patches.sh check 2>&1 | tee -a "$log"
patches_rc=${PIPESTATUS[0]}
lap "fmt, clippy and patches"
cargo build --release --workspace --all-targets --quiet || exit 2
lap "release build"
bash launch_scripts/demo.sh >/dev/null || { echo "error: the README's main command failed" >&2; exit 2; }
lap "demo"
export ROS_DOMAIN_ID=59  # the e2e tests set their own; this keeps stray nodes off domain 0
reruns=target/e2e-logs/reruns.txt
mkdir -p target/e2e-logs && : > "$reruns"  # tests/harness.rs note_rerun appends one line per rerun
# SUITE_FUZZ_SECONDS: the CDR fuzz target's fixed-time run (msgs/tests/fuzz_cdr.rs, docs/fuzzing.md).
SUITE_FUZZ_SECONDS=20 cargo test --release --workspace --no-fail-fast 2>&1 | tee -a "$log"
cargo_rc=${PIPESTATUS[0]}
lap "cargo test"
# The vendored RustDDS fixes' unit tests, with the library's own tests of the modules they touch
# (vendor/README.md); rustdds is not a workspace member, so it has its own target and uses the
# release's own Cargo.lock.
# With them the fixes for malformed traffic (issue 31) and the RTPS fuzz target's corpus replay;
# then, alone (it takes a core: beside it the time-filter test, which times a 1 kHz stream,
# failed in CI), its 30 s fixed-time run (src/fuzz_rtps.rs, docs/wire_limits.md).
(cd vendor/rustdds && CARGO_TARGET_DIR="$PWD/../../target/vendor-test" cargo test --locked --quiet --features security --lib -- discdb sedp_ dsc_ datasample simpledatareader gap encrypted_payload mio_source time_filtered keep_last taken_samples discovery_writer liveness_any \
  replay_the_rtps_corpus a_heartbeat_spanning a_forged_ a_fragmented_sample a_nack_frag a_request_below a_sample_a_forged a_reliable_read changes_map fragment info_source_or inline_qos_of entity_name_and spdp_and_stateless \
  && RUSTDDS_FUZZ_SECONDS=30 CARGO_TARGET_DIR="$PWD/../../target/vendor-test" cargo test --locked --quiet --features security --lib -- fuzz_rtps_for_a_while) 2>&1 | tee -a "$log"
vendor_rc=${PIPESTATUS[0]}
lap "vendored RustDDS tests"
timeout 300 python3 tests/foreign_peer.py 2>&1 | tee -a "$log"
peer_rc=${PIPESTATUS[0]}
# The VP6242's tool-axis task judged by Pinocchio from Cyclone DDS (issue 37 item 2).
timeout 300 python3 tests/tool_axis_peer.py 2>&1 | tee -a "$log"
tool_axis_rc=${PIPESTATUS[0]}
# The wrist sensor's payload identification and tare from rclpy, judged by Pinocchio (issue 35).
timeout 300 python3 tests/payload_peer.py 2>&1 | tee -a "$log"
payload_rc=${PIPESTATUS[0]}
timeout 300 python3 tests/fuzz_peer.py 2>&1 | tee -a "$log"
fuzz_rc=${PIPESTATUS[0]}
# 105 000 malformed RTPS datagrams on the running suite's ports (issue 31; needs root).
timeout 300 python3 tests/flood_peer.py 2>&1 | tee -a "$log"
flood_rc=${PIPESTATUS[0]}
# A secured Fast DDS participant (C++, Debian's libfastrtps) beside the secured suite (issue 34).
timeout 300 python3 tests/fastdds_peer.py 2>&1 | tee -a "$log"
fastdds_rc=${PIPESTATUS[0]}
# The rclpy test uses the interface package msgs/ as rosidl builds it (tests/msgs_env.sh).
(. tests/msgs_env.sh && timeout 300 python3 tests/rclpy_peer.py) 2>&1 | tee -a "$log"
rclpy_rc=${PIPESTATUS[0]}
(. tests/msgs_env.sh && timeout 300 python3 tests/rclpy_sim_time.py) 2>&1 | tee -a "$log"
sim_rc=${PIPESTATUS[0]}
# Ten cold starts of the suite together with a fresh rclpy participant: every node in its graph.
timeout 300 python3 tests/graph_peer.py 2>&1 | tee -a "$log"
graph_rc=${PIPESTATUS[0]}
lap "Python peers"
# Memory and the fleet (issue 32 item 9): 20 send_goal participants joining and leaving after
# 30 warm-up goals (every node's growth at most 1 MiB), then three arms on one domain.
CHURN_MAX_GROWTH_KIB=1024 timeout 600 bash tests/churn.sh 20 78 2>&1 | tee -a "$log"
churn_rc=${PIPESTATUS[0]}
FLEET_ARMS=3 FLEET_IDLE_S=5 timeout 300 python3 tests/fleet_peer.py 2>&1 | tee -a "$log"
fleet_rc=${PIPESTATUS[0]}
lap "churn and fleet"
timeout 1800 bash tests/colcon_build.sh 2>&1 | tee -a "$log"
colcon_rc=${PIPESTATUS[0]}
lap "colcon"
cat "$times"
echo "time: all $SECONDS s"
sed 's/^/rerun: /' "$reruns"
r=$(wc -l < "$reruns")
awk -v r="$r" '/^test result:/ { for (i = 1; i <= NF; i++) { if ($i ~ /^passed;?$/) p += $(i-1); if ($i ~ /^failed;?$/) f += $(i-1) } }
     /^((foreign|fuzz|rclpy|graph|flood|fastdds|tool_axis|payload)_peer|rclpy_sim_time|colcon|lint|patches): [0-9]+ passed, [0-9]+ failed$/ { p += $2; f += $4 }
     /^(churn|fleet): (PASS|FAIL) / { if ($2 == "PASS") p++; else f++ }
     END { printf "all: %d passed, %d failed, %d reruns\n", p, f, r; exit (f > 0 || p == 0) }' "$log"
sum_rc=$?
rerun_rc=0
[ "$r" -le 1 ] || { echo "error: $r reruns (at most one is allowed: a machine that paused more than once in a run hides defects)" >&2; rerun_rc=1; }
[ "$lint_fail" -eq 0 ] && [ "$patches_rc" -eq 0 ] && [ "$cargo_rc" -eq 0 ] && [ "$vendor_rc" -eq 0 ] && [ "$peer_rc" -eq 0 ] && [ "$tool_axis_rc" -eq 0 ] && [ "$payload_rc" -eq 0 ] && [ "$fuzz_rc" -eq 0 ] && [ "$flood_rc" -eq 0 ] && [ "$fastdds_rc" -eq 0 ] && [ "$rclpy_rc" -eq 0 ] && [ "$sim_rc" -eq 0 ] && [ "$graph_rc" -eq 0 ] && [ "$churn_rc" -eq 0 ] && [ "$fleet_rc" -eq 0 ] && [ "$colcon_rc" -eq 0 ] && [ "$sum_rc" -eq 0 ] && [ "$rerun_rc" -eq 0 ]
