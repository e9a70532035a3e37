#!/usr/bin/env bash
# The visualizer's scene of a recorded run (what Foxglove's 3D panel shows), drawn into a PNG.
# Usage: scripts/scene.sh RUN_DIR|BAG [--time-h H] [--out scene.png]
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "$0")/env.sh"
exec python -m pdf_planner.scene_figure "$@"
