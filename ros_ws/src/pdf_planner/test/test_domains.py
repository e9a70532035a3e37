"""Domain claims: a held ROS_DOMAIN_ID is refused to every other run on the machine."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from pdf_planner.runner.domains import CLAIMED, claim, claim_free, refusal

HOLD = ('import sys, time; from pdf_planner.runner.domains import claim; '
        'held = claim(int(sys.argv[1])); '
        'assert held is not None; print("held", flush=True); time.sleep(60)')


@pytest.fixture
def held_elsewhere(monkeypatch):
    """A domain id held by another process (the session's claim kept in the environment)."""
    monkeypatch.setenv(CLAIMED, os.environ.get(CLAIMED, ''))
    mine = claim_free(50)
    domain_id = mine.domain_id
    mine.release()
    holder = subprocess.Popen([sys.executable, '-c', HOLD, str(domain_id)],
                              stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == 'held'
    yield domain_id, holder.pid
    holder.kill()
    holder.wait()


def test_a_held_domain_is_refused_and_skipped_until_released(held_elsewhere, monkeypatch):
    domain_id, pid = held_elsewhere
    assert claim(domain_id) is None
    assert f'ROS_DOMAIN_ID {domain_id} is in use' in refusal(domain_id)
    assert f'pid {pid}' in refusal(domain_id)
    other = claim_free(domain_id)
    assert other.domain_id != domain_id and other.lock is not None
    other.release()
    monkeypatch.setenv(CLAIMED, str(domain_id))       # as a child of the holder sees it
    inherited = claim(domain_id)
    assert inherited is not None and inherited.lock is None


def test_the_runner_refuses_a_held_domain_before_it_writes_anything(held_elsewhere, tmp_path):
    domain_id, _ = held_elsewhere
    out = tmp_path / 'run'
    result = subprocess.run(
        [sys.executable, '-m', 'pdf_planner.runner', '--domain-id', str(domain_id),
         '--hours', '0.01', '--out', str(out)], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert f'ROS_DOMAIN_ID {domain_id} is in use' in result.stderr
    assert not out.exists()


def test_the_claim_does_not_depend_on_tmpdir(held_elsewhere, tmp_path):
    """Another TMPDIR is no other machine: the claim lives in one place for all."""
    domain_id, _ = held_elsewhere
    result = subprocess.run(
        [sys.executable, '-c', 'import sys; from pdf_planner.runner.domains import claim; '
         'print(claim(int(sys.argv[1])) is None)', str(domain_id)],
        capture_output=True, text=True, timeout=60,
        env={**os.environ, 'TMPDIR': str(tmp_path), CLAIMED: ''})
    assert result.stdout.strip() == 'True', result.stdout + result.stderr


def test_a_claim_is_held_by_the_processes_given_its_lock_until_the_last_exits(monkeypatch):
    monkeypatch.setenv(CLAIMED, os.environ.get(CLAIMED, ''))   # the session's, put back after
    mine = claim_free(60)
    domain_id = mine.domain_id
    child = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'],
                             pass_fds=mine.descriptors())
    try:
        mine.release()
        assert claim(domain_id) is None                  # the child still holds it
        child.kill()
        child.wait()
        again = claim(domain_id)
        assert again is not None
        again.release()
    finally:
        if child.poll() is None:
            child.kill()
