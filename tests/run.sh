#!/usr/bin/env bash
# The project's test command: everything the tests need, then every test of the workspace.
# Works on a fresh machine with only Rust installed (the core tests need nothing else).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --workspace --all-targets --quiet
cargo test --workspace --quiet 2>&1 | tee /tmp/manipulator-tests.log
# The seed examples must also run as the README's main command does.
bash launch_scripts/demo.sh >/dev/null
