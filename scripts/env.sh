# Sourced by every script (and by you: `source scripts/env.sh`): the venv, ROS 2 Jazzy, the
# workspace overlay and DDS isolation. Uses a system ROS 2 Jazzy (/opt/ros/jazzy) where one is
# installed, else the PyPI wheels in .venv/.
PDF_PLANNER_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export PDF_PLANNER_ROOT
PDF_PLANNER_VENV="${PDF_PLANNER_ROOT}/.venv"
PDF_PLANNER_SYSTEM_ROS="${PDF_PLANNER_SYSTEM_ROS:-/opt/ros/jazzy}"
export PDF_PLANNER_VENV PDF_PLANNER_SYSTEM_ROS
# The ROS and colcon setup scripts read unset variables: relax `set -u` while sourcing them.
case $- in *u*) pdf_planner_nounset=1; set +u ;; *) pdf_planner_nounset=0 ;; esac

if [ -f "${PDF_PLANNER_SYSTEM_ROS}/setup.bash" ]; then
  PDF_PLANNER_ROS_SOURCE=system
  # shellcheck disable=SC1091
  source "${PDF_PLANNER_SYSTEM_ROS}/setup.bash"
else
  PDF_PLANNER_ROS_SOURCE=wheels
fi
export PDF_PLANNER_ROS_SOURCE

if [ -x "${PDF_PLANNER_VENV}/bin/python" ]; then
  export VIRTUAL_ENV="${PDF_PLANNER_VENV}"
  case ":${PATH}:" in
    *":${PDF_PLANNER_VENV}/bin:"*) ;;
    *) export PATH="${PDF_PLANNER_VENV}/bin:${PATH}" ;;
  esac
  if [ "${PDF_PLANNER_ROS_SOURCE}" = wheels ]; then
    case ":${AMENT_PREFIX_PATH:-}:" in
      *":${PDF_PLANNER_VENV}:"*) ;;
      *) export AMENT_PREFIX_PATH="${PDF_PLANNER_VENV}${AMENT_PREFIX_PATH:+:${AMENT_PREFIX_PATH}}" ;;
    esac
    case ":${CMAKE_PREFIX_PATH:-}:" in
      *":${PDF_PLANNER_VENV}:"*) ;;
      *) export CMAKE_PREFIX_PATH="${PDF_PLANNER_VENV}${CMAKE_PREFIX_PATH:+:${CMAKE_PREFIX_PATH}}" ;;
    esac
  fi
fi

if [ -f "${PDF_PLANNER_ROOT}/ros_ws/install/local_setup.sh" ]; then
  # shellcheck disable=SC1091
  COLCON_CURRENT_PREFIX="${PDF_PLANNER_ROOT}/ros_ws/install" \
    source "${PDF_PLANNER_ROOT}/ros_ws/install/local_setup.sh"
fi

# DDS: stay on this host unless told otherwise; tests pick their own ROS_DOMAIN_ID.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export PYTHONUNBUFFERED=1
[ "${pdf_planner_nounset}" = 1 ] && set -u
unset pdf_planner_nounset
