#!/usr/bin/env bash
# Bootstrap (scripts/setup.sh) then run the whole pytest suite: test/ and the package's tests.
# Extra arguments go to pytest, e.g. `scripts/test.sh -k planner -x`.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"${ROOT}/scripts/setup.sh"
# shellcheck disable=SC1091
source "${ROOT}/scripts/env.sh"
cd "${ROOT}"
printf '[test] pytest on test/ and ros_ws/src/pdf_planner/test/\n'
exec python -m pytest "$@"
