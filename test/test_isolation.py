"""Test-session isolation (conftest.py, pytest.ini): a test, failed or not, takes its nodes
with it."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

TESTS = '''
import rclpy
from std_msgs.msg import String

from pdf_planner.nodes import topics
from ros_helpers import ros_context, spin_until, spinning


def test_a_failing_test_that_latched_a_message():
    with ros_context() as context:
        node = rclpy.create_node('failing', context=context)
        node.create_publisher(String, '/isolation', topics.LATCHED).publish(String(data='stale'))
        assert False, 'fails on purpose'


def test_the_next_test_hears_nothing_of_it():
    heard = []
    with ros_context() as context:
        node = rclpy.create_node('next', context=context)
        node.create_subscription(String, '/isolation', lambda msg: heard.append(msg.data),
                                 topics.LATCHED)
        with spinning(context, node) as executor:
            spin_until(executor, lambda: bool(heard), timeout_s=3.0)
    assert heard == []


def test_a_test_that_leaves_its_node_in_a_cycle():
    with ros_context() as context:
        node = rclpy.create_node('left_behind', context=context)
        node.subscription = node.create_subscription(String, '/left_behind', print, 1)
        node.itself = node


def test_the_next_test_meets_no_reader_of_it():
    with ros_context() as context:
        node = rclpy.create_node('next', context=context)
        publisher = node.create_publisher(String, '/left_behind', 1)
        with spinning(context, node) as executor:
            spin_until(executor, lambda: publisher.get_subscription_count() > 0, timeout_s=3.0)
            assert publisher.get_subscription_count() == 0
'''


def test_no_test_leaves_its_participant_to_the_next(tmp_path):
    """A failure is one failure: its frames (pytest's post-mortem traceback, and a plugin's
    record of it) would keep its participant alive, and its latched messages reach every later
    late joiner of the session (seen: one failure turning into fifteen). A node a test leaves
    in a reference cycle lives until a collection, its readers matched by the next tests
    (seen: a second /clock subscriber)."""
    (tmp_path / 'test_sequence.py').write_text(TESTS, encoding='utf-8')
    search_path = os.pathsep.join(
        [str(ROOT), str(ROOT / 'test'), os.environ.get('PYTHONPATH', '')])
    result = subprocess.run(
        [sys.executable, '-m', 'pytest', '-q', '-n', '0', '-p', 'no:cacheprovider',
         '-c', str(ROOT / 'pytest.ini'), '--rootdir', str(tmp_path), '-p', 'conftest',
         str(tmp_path / 'test_sequence.py')],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
        env={**os.environ, 'PYTHONPATH': search_path})
    assert '1 failed, 3 passed' in result.stdout, result.stdout + result.stderr
    assert 'test_a_failing_test_that_latched_a_message' in result.stdout
