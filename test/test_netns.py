"""Two hosts: the simulator and some planners in network namespaces joined by a veth pair."""
from __future__ import annotations

import json
import os
import re
import subprocess
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / 'scripts' / 'netns_mission.sh'
SECONDS = 60


def test_mission_across_a_veth_link(tmp_path):
    out = tmp_path / 'run'
    result = subprocess.run(
        ['bash', str(SCRIPT), '--out', str(out), '--auvs', '3', '--seconds', str(SECONDS)],
        capture_output=True, text=True, timeout=240,
        env={**os.environ, 'XDG_CACHE_HOME': str(tmp_path / 'cache')})
    assert result.returncode == 0, result.stdout + result.stderr
    summary = json.loads((out / 'summary.json').read_text(encoding='utf-8'))
    assert summary['completed'] and summary['simulated_s'] == SECONDS
    assert summary['stale_planners_at_end'] == []
    match = re.search(r'auv host received (\d+) B and sent (\d+) B', result.stdout)
    assert match, result.stdout
    received, sent = (int(value) for value in match.groups())
    # every step, a FleetState in and a HeadingCommand out for each of the 2 remote planners
    assert received > SECONDS * 2 * 100 and sent > SECONDS * 2 * 100, (received, sent)
    simulator_log = (out / 'logs' / 'simulator.log').read_text(encoding='utf-8')
    assert 'starting with 3/3 planners' in simulator_log
    for auv_id in (1, 2):
        assert 'AUV' in (out.parent / f'run.planner_{auv_id}.log').read_text(encoding='utf-8')
