#!/usr/bin/env bash
# Run a mission (default: the paper's Section V): bootstraps if needed, starts every node as its
# own process, shows progress, leaves the bag, summary.json and the logs in --out DIR.
# Usage: scripts/run_mission.sh [--scenario FILE] [--hours H] [--out DIR] [--set key=value ...]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"${ROOT}/scripts/setup.sh"
# shellcheck disable=SC1091
source "${ROOT}/scripts/env.sh"
exec python -m pdf_planner.runner "$@"
