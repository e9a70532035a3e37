"""Test-session isolation: a DDS domain of our own, discovery on this host, no stray processes."""
import os
import signal
import warnings
from pathlib import Path

import pytest

os.environ['ROS_DOMAIN_ID'] = os.environ.get('PDF_PLANNER_TEST_DOMAIN_ID',
                                             str(1 + os.getpid() % 100))
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
SESSION_MARK = f'PDF_PLANNER_TEST_SESSION={os.getpid()}'
os.environ['PDF_PLANNER_TEST_SESSION'] = str(os.getpid())


def stray_processes() -> list[int]:
    """Processes other than this one that inherited this session's environment mark."""
    found = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            environment = (entry / 'environ').read_bytes().split(b'\0')
        except OSError:
            continue
        if SESSION_MARK.encode() in environment:
            found.append(int(entry.name))
    return found


@pytest.fixture(autouse=True)
def reap_stray_processes():
    """After each test, kill the node processes it left behind (a failed test must not leave
    nodes publishing into the next one's domain), and say so."""
    yield
    leftovers = stray_processes()
    for pid in leftovers:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    if leftovers:
        warnings.warn(f'killed {len(leftovers)} processes left behind by this test')
