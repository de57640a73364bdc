#!/usr/bin/env bash
# Runs the core's criterion benchmarks and Pinocchio's Python binding side by side, then prints
# the report (medians, growth with the number of joints, ratio to Pinocchio).
set -euo pipefail
cd "$(dirname "$0")/.."
. tests/python_env.sh  # Pinocchio (pin) at the pinned version
cargo bench -p manipulator_core --bench core
python3 tools/bench_report.py
