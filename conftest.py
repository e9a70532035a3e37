"""Test-session isolation: a DDS domain of our own (claimed, see pdf_planner.runner.domains),
discovery on this host, no stray processes."""
import gc
import os
import signal
import sys
import tempfile
import warnings
from pathlib import Path

import pytest

from pdf_planner.runner.domains import claim, claim_free, refusal

if 'PDF_PLANNER_TEST_DOMAIN_ID' in os.environ:
    DOMAIN = claim(int(os.environ['PDF_PLANNER_TEST_DOMAIN_ID']))
    if DOMAIN is None:
        raise pytest.UsageError(refusal(int(os.environ['PDF_PLANNER_TEST_DOMAIN_ID'])))
else:
    DOMAIN = claim_free(1 + os.getpid() % 100)      # held for the session, never shared
os.environ['ROS_DOMAIN_ID'] = str(DOMAIN.domain_id)
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
CACHE_HOME = tempfile.TemporaryDirectory(prefix='pdf_planner_test_cache_')
os.environ['XDG_CACHE_HOME'] = CACHE_HOME.name       # never the user's trained models or weights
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


def pytest_collection_finish(session):
    """Freeze what collection made (the modules imported and their objects): the collection
    after each test then walks only what tests made (30 ms a test here, not 120)."""
    gc.collect()
    gc.freeze()


@pytest.fixture(autouse=True)
def collect_what_a_test_left():
    """After each test, collect what it left in reference cycles: its nodes among them, whose
    DDS participant would otherwise live on into the next tests of the session, matching their
    endpoints (seen: a second /clock subscriber) and handing them its latched messages. A failed
    test's frames go first: pytest keeps them for post-mortem debugging (sys.last_*)."""
    yield
    sys.last_type = sys.last_value = sys.last_traceback = None
    gc.collect()
