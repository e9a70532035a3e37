#!/usr/bin/env bash
# Idempotent bootstrap: venv with the pinned packages, repaired ROS wheel CMake files, colcon build
# of ros_ws/. A second run with nothing changed only checks stamps and finishes in seconds.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${ROOT}/.venv"
REQUIREMENTS="${ROOT}/requirements.txt"
SYSTEM_ROS="${PDF_PLANNER_SYSTEM_ROS:-/opt/ros/jazzy}"

stage() { printf '[setup] %s\n' "$*"; }
fail() { printf '[setup] ERROR: %s\n' "$*" >&2; exit 1; }
digest() { sha256sum | cut -d' ' -f1; }

if [ -f "${SYSTEM_ROS}/setup.bash" ]; then
  ros_source=system
  python_cmd="${PYTHON:-python3}"
else
  ros_source=wheels
  python_cmd="${PYTHON:-python3.11}"
fi

stage "1/4 python: ${python_cmd} (ROS 2 Jazzy from ${ros_source})"
command -v "${python_cmd}" >/dev/null 2>&1 || fail "${python_cmd} not found; install CPython 3.11 or set PYTHON"
if [ "${ros_source}" = wheels ]; then
  version="$("${python_cmd}" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
  [ "${version}" = 3.11 ] || fail "the ROS 2 Jazzy wheels need CPython 3.11, ${python_cmd} is ${version}"
fi
if [ ! -x "${VENV}/bin/python" ]; then
  venv_flags=()
  [ "${ros_source}" = system ] && venv_flags+=(--system-site-packages)
  "${python_cmd}" -m venv "${venv_flags[@]}" "${VENV}" || fail "could not create ${VENV}"
fi

stage "2/4 packages: pinned in requirements.txt"
if [ "${ros_source}" = system ]; then
  pins="$(sed '/^# --- ROS 2 Jazzy/,$d' "${REQUIREMENTS}")"
else
  pins="$(cat "${REQUIREMENTS}")"
fi
pins_digest="$(printf '%s\n%s\n' "${ros_source}" "${pins}" | digest)"
if [ "$(cat "${VENV}/.pins.sha256" 2>/dev/null)" != "${pins_digest}" ]; then
  printf '%s\n' "${pins}" > "${VENV}/requirements.lock"
  "${VENV}/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps \
    -r "${VENV}/requirements.lock" 2> >(grep -v "is ignored: it is neither a file nor a directory" >&2) \
    || fail "pip could not install the pinned packages (see above)"
  printf '%s\n' "${pins_digest}" > "${VENV}/.pins.sha256"
  rm -f "${VENV}/.cmake-repaired"
else
  stage "    up to date"
fi

stage "3/4 ROS wheels: repair CMake paths"
if [ "${ros_source}" = wheels ] && [ ! -f "${VENV}/.cmake-repaired" ]; then
  "${VENV}/bin/python" - "${VENV}" <<'PY' || fail "could not repair the wheels' CMake files"
"""Point the wheels' CMake exports, built under /opt/python/cp311-cp311, at this venv."""
import pathlib
import sys
import sysconfig

import numpy

venv = pathlib.Path(sys.argv[1])
site_packages = sysconfig.get_paths(vars={'base': str(venv), 'platbase': str(venv)})['purelib']
replacements = [
    ('/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include', numpy.get_include()),
    ('/opt/python/cp311-cp311/lib/python3.11/site-packages', site_packages),
    ('/opt/python/cp311-cp311/include/python3.11', sysconfig.get_paths()['include']),
]
changed = 0
for path in (venv / 'share').rglob('*.cmake'):
    text = path.read_text(encoding='utf-8')
    new_text = text
    for old, new in replacements:
        new_text = new_text.replace(old, new)
    if new_text != text:
        path.write_text(new_text, encoding='utf-8')
        changed += 1
print(f'[setup]     rewrote {changed} CMake files')
PY
  touch "${VENV}/.cmake-repaired"
else
  stage "    up to date"
fi

stage "4/4 workspace: colcon build of ros_ws/"
# shellcheck disable=SC1091
source "${ROOT}/scripts/env.sh"
sources_digest="$(cd "${ROOT}/ros_ws/src" && find . -type f \( -name '*.msg' -o -name '*.srv' \
  -o -name 'CMakeLists.txt' -o -name 'package.xml' -o -name 'setup.py' -o -name 'setup.cfg' \
  -o -path '*/config/*' -o -path '*/resource/*' \) -print0 | sort -z | xargs -0 sha256sum
  find . -name '*.py' -not -path '*/__pycache__/*' | sort)"
# (Python sources are symlinked into the install: edits need no build, new files do.)
sources_digest="$(printf '%s\n' "${sources_digest}" | digest)"
stamp="${ROOT}/ros_ws/install/.sources.sha256"
if [ "$(cat "${stamp}" 2>/dev/null)" != "${sources_digest}|${pins_digest}" ]; then
  (cd "${ROOT}/ros_ws" && colcon --log-base log build --symlink-install \
      --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="${VENV}/bin/python" \
      > "${ROOT}/ros_ws/build.log" 2>&1) \
    || { tail -n 40 "${ROOT}/ros_ws/build.log" >&2; fail "colcon build failed (full log: ros_ws/build.log)"; }
  printf '%s\n' "${sources_digest}|${pins_digest}" > "${stamp}"
  # shellcheck disable=SC1091
  source "${ROOT}/scripts/env.sh"
else
  stage "    up to date"
fi
# The compiled kernels live in numba's cache beside the core sources: checked (imports, then a
# compile or cache load) once per version of those sources and of the workspace.
kernels_dir="${ROOT}/ros_ws/src/pdf_planner/pdf_planner/core"
kernels_digest="$(find "${kernels_dir}" -name '*.py' | LC_ALL=C sort \
  | while read -r source; do cat "${source}"; done | cat - "${stamp}" | digest)"
kernels_stamp="${kernels_dir}/__pycache__/kernels.sha256"
if [ "$(cat "${kernels_stamp}" 2>/dev/null)" != "${kernels_digest}" ]; then
  python -c 'import rclpy, pdf_planner_msgs.msg, pdf_planner' \
    || fail "the workspace built but its packages do not import"
  python -c 'from pdf_planner.core.planning import planner
from pdf_planner.core.simulation import mission
planner.compile_kernels()
mission.compile_kernels()' \
    || fail "numba could not compile the planner's and the simulator's kernels (see above)"
  mkdir -p "$(dirname "${kernels_stamp}")" && printf '%s\n' "${kernels_digest}" > "${kernels_stamp}"
fi
stage "done: source scripts/env.sh to use it"
