#!/usr/bin/env bash
# The main job on the embedded default (planar 3R). The node suite is not built yet, so this
# runs the two redundant-arm examples of seed 000 section 5.2 in the core library at 1 kHz and
# prints their outcome, with and without the null-space task. Builds what it runs (release).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet -p manipulator_core --bin seed_examples
exec ./target/release/seed_examples "$@"
