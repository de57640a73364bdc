#!/usr/bin/env bash
# Soak: the suite (planar 3R, simulated plant) takes goals back to back for MINUTES (default 10)
# from one Cyclone DDS peer while about 5 participants a minute (Cyclone DDS and rclpy by turns)
# join and leave; every goal must be reached, and after a 5-minute warm-up every node's RSS slope
# (a least-squares fit over one sample a minute) must stay under 5 KiB a minute. Environment:
# SOAK_DOMAIN, SOAK_PARTICIPANTS, SOAK_WARMUP_MIN, SOAK_MAX_SLOPE, SOAK_BIN (another build's
# binaries). Runs in the tests' Python environment (tests/python_env.sh makes it if needed);
# suite.sh builds the binaries if they are missing.
#   bash launch_scripts/soak.sh [MINUTES]
set -euo pipefail
cd "$(dirname "$0")/.."
. tests/python_env.sh
SOAK_MINUTES="${1:-10}" exec python3 tests/soak_peer.py
