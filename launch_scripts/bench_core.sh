#!/usr/bin/env bash
# Runs the core's criterion benchmarks and Pinocchio's Python binding side by side, then prints
# the report (medians, growth with the number of joints, ratio to Pinocchio).
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install --quiet --disable-pip-version-check pin >/dev/null 2>&1 || echo "note: could not install pin; report without Pinocchio" >&2
cargo bench -p manipulator_core --bench core
python3 tools/bench_report.py
