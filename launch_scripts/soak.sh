#!/usr/bin/env bash
# Soak: the suite (planar 3R, simulated plant) takes goals back to back for MINUTES (default 10)
# from one Cyclone DDS peer; every goal must be reached and no node's memory may grow more than
# 10 % after the first minute. Runs in the tests' Python environment (tests/python_env.sh makes
# it if needed); suite.sh builds the binaries if they are missing.
#   bash launch_scripts/soak.sh [MINUTES]
set -euo pipefail
cd "$(dirname "$0")/.."
. tests/python_env.sh
SOAK_MINUTES="${1:-10}" exec python3 tests/soak_peer.py
