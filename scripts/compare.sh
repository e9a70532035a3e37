#!/usr/bin/env bash
# The PDF planner with each attraction beside its baselines (static, w_f = 0, Lloyd), on optimized
# and equal weights, a w_E sweep and 20 draws of the fleet deployed on f*(x, 0), on one scenario
# and seed; writes the table and figures (scripts/report.sh: static sensors sampled from f*(x, 0),
# 32 draws, beside every run).
# Usage: scripts/compare.sh [--hours 2] [--out DIR] [--energy-weights 0,4,16,64]
#        [--sampled-draws 20] [--set key=value ...]
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "$0")/env.sh"
exec python -m pdf_planner.compare "$@"
