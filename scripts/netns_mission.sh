#!/usr/bin/env bash
# A mission across two "hosts": network namespaces joined by a veth pair, so that DDS discovery
# and traffic cross a real network interface. Host "shore" runs the mission runner (simulator,
# current field, mixture optimizer, recorder) and planner 0; host "auv" runs the other planners.
# Needs root (ip netns, iproute2). Prints the bytes that crossed the veth and the summary.
# Usage: scripts/netns_mission.sh [--out DIR] [--auvs N] [--seconds S]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="/tmp/netns_mission-$(date +%Y%m%dT%H%M%S)"   # new for each run: the runner refuses a used one
AUVS=3
SECONDS_SIM=120
while [ $# -gt 0 ]; do
  case "$1" in
    --out) OUT="$2"; shift 2 ;;
    --auvs) AUVS="$2"; shift 2 ;;
    --seconds) SECONDS_SIM="$2"; shift 2 ;;
    *) echo "usage: $0 [--out DIR] [--auvs N] [--seconds S]" >&2; exit 2 ;;
  esac
done
# shellcheck disable=SC1091
source "${ROOT}/scripts/env.sh"
SHORE="pdfp_shore_$$"
AUV="pdfp_auv_$$"
SHORE_IF="pdfs$$"
AUV_IF="pdfa$$"
PLANNER="${ROOT}/ros_ws/install/pdf_planner/lib/pdf_planner/planner"
PIDS=()

cleanup() {
  for pid in "${PIDS[@]}"; do kill -INT "${pid}" 2>/dev/null || true; done
  for pid in "${PIDS[@]}"; do wait "${pid}" 2>/dev/null || true; done
  ip netns del "${SHORE}" 2>/dev/null || true
  ip netns del "${AUV}" 2>/dev/null || true
}
trap cleanup EXIT

ip netns add "${SHORE}"
ip netns add "${AUV}"
ip link add "${SHORE_IF}" type veth peer name "${AUV_IF}"
ip link set "${SHORE_IF}" netns "${SHORE}"
ip link set "${AUV_IF}" netns "${AUV}"
ip -n "${SHORE}" addr add 10.231.0.1/24 dev "${SHORE_IF}"
ip -n "${AUV}" addr add 10.231.0.2/24 dev "${AUV_IF}"
for pair in "${SHORE}:${SHORE_IF}" "${AUV}:${AUV_IF}"; do
  ns="${pair%%:*}"; dev="${pair#*:}"
  ip -n "${ns}" link set lo up
  ip -n "${ns}" link set "${dev}" up multicast on
  ip -n "${ns}" route add 224.0.0.0/4 dev "${dev}"     # DDS discovery is multicast
done

# Inside the namespaces: discovery over the subnet, and UDP only (no shared-memory shortcut,
# which /dev/shm, shared by both namespaces of this one machine, would otherwise allow).
export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
export FASTDDS_BUILTIN_TRANSPORTS=UDPv4
export XDG_CACHE_HOME="${XDG_CACHE_HOME:-${OUT}.cache}"
mkdir -p "$(dirname "${OUT}")"
SCENARIO="${OUT}.scenario.yaml"
python - "${SCENARIO}" "${AUVS}" "${SECONDS_SIM}" <<'PY'
import sys
import yaml
from pdf_planner.core.scenario import default_scenario_path
path, count, seconds = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
raw = yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))
raw['name'] = 'netns_mission'
raw['time']['end_s'] = raw['time']['start_s'] + seconds
raw['fleet']['count'] = count
raw['fleet']['initial_positions_m'] = raw['fleet']['initial_positions_m'][:count]
raw['track_detection']['grid_cells'] = [32, 32]
raw['current']['max_epochs'] = 60
open(path, 'w', encoding='utf-8').write(yaml.safe_dump(raw, sort_keys=False))
PY

start_planner() {  # namespace auv_id
  ip netns exec "$1" "${PLANNER}" --ros-args -p scenario:="${SCENARIO}" -p auv_id:="$2" \
    -r __ns:=/auv_"$2" > "${OUT}.planner_$2.log" 2>&1 &
  PIDS+=("$!")
}
start_planner "${SHORE}" 0
for ((auv = 1; auv < AUVS; auv++)); do start_planner "${AUV}" "${auv}"; done

status=0
ip netns exec "${SHORE}" python -m pdf_planner.runner --scenario "${SCENARIO}" \
  --out "${OUT}" --external-planners --step-deadline 5 || status=$?
echo "[netns] planners 1..$((AUVS - 1)) ran in namespace ${AUV}, the rest in ${SHORE}"
ip -n "${AUV}" -s link show "${AUV_IF}" | sed -n '3,6p' | sed 's/^/[netns] veth auv side: /'
TX_BYTES=$(ip netns exec "${AUV}" cat "/sys/class/net/${AUV_IF}/statistics/tx_bytes")
RX_BYTES=$(ip netns exec "${AUV}" cat "/sys/class/net/${AUV_IF}/statistics/rx_bytes")
echo "[netns] auv host received ${RX_BYTES} B and sent ${TX_BYTES} B over ${AUV_IF}"
exit "${status}"
