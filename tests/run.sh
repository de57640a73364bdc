#!/usr/bin/env bash
# The project's test command: everything the tests need, then every test of the workspace.
# Works on a fresh machine with only Rust installed (the core tests need nothing else).
set -euo pipefail
cd "$(dirname "$0")/.."
log=$(mktemp)
trap 'rm -f "$log"' EXIT
cargo build --workspace --all-targets --quiet
# The seed examples must also run as the README's main command runs them.
bash launch_scripts/demo.sh >/dev/null
cargo test --workspace 2>&1 | tee "$log"
# One closing line over all test binaries (cargo prints one per binary, the last for doc tests).
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($i ~ /^passed;?$/) p += $(i-1); if ($i ~ /^failed;?$/) f += $(i-1) } }
     END { printf "all: %d passed, %d failed\n", p, f; exit (f > 0 || p == 0) }' "$log"
