#!/usr/bin/env bash
# Replay a recorded bag: scripts/replay.sh BAG [--rate X] [--topics T ...] [--ros-args ...]
# --rate 0 publishes as fast as possible; /clock is republished (or synthesized from log times).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "${ROOT}/scripts/env.sh"
EXECUTABLE="${ROOT}/ros_ws/install/pdf_planner/lib/pdf_planner/replay"
if [ -x "${EXECUTABLE}" ]; then
  exec "${EXECUTABLE}" "$@"
fi
export PYTHONPATH="${ROOT}/ros_ws/src/pdf_planner${PYTHONPATH:+:${PYTHONPATH}}"
exec python -m pdf_planner.nodes.replay "$@"
