#!/usr/bin/env bash
# The PDF planner with each attraction beside its baselines (static, static sampled from f*(x, 0),
# w_f = 0, Lloyd), on optimized and equal weights, and a w_E sweep, on one scenario and seed;
# writes the table and figures (scripts/report.sh).
# Usage: scripts/compare.sh [--hours 2] [--out DIR] [--energy-weights 0,4,16,64] [--set key=value ...]
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "$0")/env.sh"
exec python -m pdf_planner.compare "$@"
