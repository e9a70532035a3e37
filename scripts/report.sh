#!/usr/bin/env bash
# Metrics, table and figures of a recorded run, or of a scripts/compare.sh directory.
# Usage: scripts/report.sh RUN_DIR [--tracks-per-time N] [--seed S]
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "$0")/env.sh"
exec python -m pdf_planner.report "$@"
