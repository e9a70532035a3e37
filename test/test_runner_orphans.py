"""No orphans: the runner killed with -9, or interrupted twice, leaves no node running, and the
domain it claimed is free once (and only once) its nodes are gone."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rosbags.rosbag2 import Reader

from mission_fixtures import small_scenario
from pdf_planner.runner.domains import CLAIMED, claim, claim_free
from test_faults import node_processes, progress_times


@pytest.fixture(autouse=True)
def session_claim_kept(monkeypatch):
    """Claiming and releasing here changes PDF_PLANNER_DOMAIN_CLAIMED: the session's comes back."""
    monkeypatch.setenv(CLAIMED, os.environ.get(CLAIMED, ''))


def free_domain() -> int:
    """A domain id no one holds now, not this session's (the runner must claim one itself),
    searched from an id of this xdist worker's own: two workers that searched from the same id
    found the same free one, and one's runner then refused the domain the other's held."""
    worker = int(os.environ.get('PYTEST_XDIST_WORKER', 'gw0').removeprefix('gw') or 0)
    held = claim_free(50 + 25 * (worker % 2))
    domain_id = held.domain_id
    held.release()
    return domain_id


def runner_on_own_domain(scenario: Path, out: Path, domain_id: int,
                         cache: Path) -> subprocess.Popen:
    """A mission runner that claims domain_id itself (not inheriting this session's claim)."""
    environment = {key: value for key, value in os.environ.items() if key != CLAIMED}
    environment.update(XDG_CACHE_HOME=str(cache), ROS_DOMAIN_ID=str(domain_id))
    return subprocess.Popen(
        [sys.executable, '-m', 'pdf_planner.runner', '--scenario', str(scenario),
         '--out', str(out), '--max-real-time-factor', '50'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=environment)


def wait_until(predicate, timeout_s: float) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.1)
    return predicate()


def test_kill_9_of_the_runner_ends_every_node_and_then_frees_the_domain(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=3, end_s=32400.0,
                              track_detection={'grid_cells': [32, 32]})
    out = tmp_path / 'run'
    domain_id = free_domain()
    runner = runner_on_own_domain(scenario, out, domain_id, tmp_path / 'cache')
    lines: list[str] = []
    try:
        for t_sim in progress_times(runner, lines):
            if t_sim > 0.0:
                break
        nodes = node_processes(out)
        assert len(nodes) == 4, ''.join(lines)    # recorder, field, optimizer, sim + planners
        runner.kill()
        runner.wait(timeout=10)
        assert claim(domain_id) is None                 # the nodes still hold it
        assert wait_until(lambda: not node_processes(out), 20.0), node_processes(out)
    finally:
        for pid, _ in node_processes(out).values():
            os.kill(pid, signal.SIGKILL)
    # a process leaves /proc's command lines (its memory released) before its descriptors,
    # the claim's lock among them, are closed: the claim is free a moment later
    claims: list = []
    assert wait_until(lambda: claims.append(claim(domain_id)) or claims[-1] is not None, 5.0), \
        'the domain stayed claimed after every node exited'
    claims[-1].release()
    assert (out / 'bag' / 'metadata.yaml').is_file()   # SIGTERM: the recorder finished it
    with Reader(out / 'bag') as reader:
        assert reader.message_count > 0


def test_a_second_ctrl_c_hurries_the_stop_instead_of_breaking_it(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=3, end_s=32400.0,
                              track_detection={'grid_cells': [32, 32]})
    out = tmp_path / 'run'
    runner = runner_on_own_domain(scenario, out, free_domain(), tmp_path / 'cache')
    lines: list[str] = []
    try:
        for t_sim in progress_times(runner, lines):
            if t_sim > 0.0:
                break
        runner.send_signal(signal.SIGINT)
        time.sleep(0.2)                                 # the nodes are being stopped
        runner.send_signal(signal.SIGINT)
        began = time.monotonic()
        code = runner.wait(timeout=30)
        assert runner.stdout is not None
        lines.extend(runner.stdout)
    finally:
        if runner.poll() is None:
            runner.kill()
    output = ''.join(lines)
    assert code == 130, output
    assert time.monotonic() - began < 15.0
    assert 'Traceback' not in output and 'KeyboardInterrupt' not in output, output
    assert node_processes(out) == {}, output
    for log in (out / 'logs').glob('*.log'):
        assert 'KeyboardInterrupt' not in log.read_text(encoding='utf-8', errors='replace'), log


def test_ctrl_c_while_the_nodes_start_leaves_no_traceback_and_no_node(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=3, end_s=32400.0,
                              track_detection={'grid_cells': [32, 32]})
    out = tmp_path / 'run'
    runner = runner_on_own_domain(scenario, out, free_domain(), tmp_path / 'cache')
    try:
        assert runner.stdout is not None
        lines = [runner.stdout.readline()]                  # '[mission] ...: 3 AUVs, ...'
        assert wait_until(lambda: len(node_processes(out)) == 4, 30.0), lines
        runner.send_signal(signal.SIGINT)                   # the nodes are still importing
        code = runner.wait(timeout=30)
        lines.extend(runner.stdout)
    finally:
        if runner.poll() is None:
            runner.kill()
    output = ''.join(lines)
    assert code in (1, 130), output
    assert 'Traceback' not in output, output
    assert wait_until(lambda: node_processes(out) == {}, 10.0), output
    for log in (out / 'logs').glob('*.log'):
        text = log.read_text(encoding='utf-8', errors='replace')
        assert 'Traceback' not in text and 'KeyboardInterrupt' not in text, (log, text)
