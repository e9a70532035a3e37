#!/usr/bin/env bash
# P_t (paper eq. 8) of a scenario's Gaussian mixture as JSON; --optimize adds the optimized weights.
# Usage: scripts/coverage.sh [--mixture FILE.yaml] [--set key=value ...] [--optimize]
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "$0")/env.sh"
exec python -m pdf_planner.coverage_cli "$@"
