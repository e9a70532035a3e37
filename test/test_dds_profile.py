"""The Fast DDS profile the mission runner gives every node: Fast DDS loads it, no error."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

from rclpy.node import Node
from std_msgs.msg import String

from pdf_planner.core.scenario import package_config_path
from pdf_planner.runner.mission import DDS_PROFILES_FILE, DDS_PROFILES_VARIABLE
from ros_helpers import ros_context, spin_until, spinning

PUBLISH = '''
import rclpy
from rclpy.node import Node
from std_msgs.msg import String
rclpy.init()
node = Node('profile_check')
node.create_publisher(String, 'profile_check', 10).publish(String(data='x'))
print('published')
node.destroy_node()
rclpy.shutdown()
'''


def publish_with(profile: Path) -> str:
    """Output of a process that publishes once with Fast DDS reading profile."""
    result = subprocess.run([sys.executable, '-c', PUBLISH], capture_output=True, text=True,
                            timeout=60, env={**os.environ, DDS_PROFILES_VARIABLE: str(profile)})
    assert result.returncode == 0, result.stdout + result.stderr
    return result.stdout + result.stderr


def test_fast_dds_loads_the_shipped_profile_without_an_error():
    output = publish_with(package_config_path(DDS_PROFILES_FILE))
    assert 'published' in output and 'XMLPARSER' not in output, output


def test_a_broken_profile_is_reported(tmp_path):
    broken = tmp_path / 'broken.xml'
    broken.write_text(package_config_path(DDS_PROFILES_FILE).read_text(encoding='utf-8')
                      .replace('<sec>0</sec>', '<sec>zero</sec>'), encoding='utf-8')
    assert 'XMLPARSER' in publish_with(broken)


def test_a_killed_participant_is_dropped_within_the_profiles_lease(tmp_path):
    """The profile's 5 s lease, not Fast DDS's 20 s: a killed node's endpoints go in seconds
    (a restarted planner's process was otherwise, at times, cut off from the others' data)."""
    topic = f'lease_check_{os.getpid()}'    # no publisher of the other tests can count
    script = PUBLISH.replace("'profile_check', 10", f"'{topic}', 10").replace(
        "print('published')", "print('published', flush=True)\nimport time\ntime.sleep(60)")
    child = subprocess.Popen(
        [sys.executable, '-c', script], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        text=True, env={**os.environ, DDS_PROFILES_VARIABLE: str(
            package_config_path(DDS_PROFILES_FILE))})
    try:
        with ros_context() as context:
            node = Node('lease_check', context=context)
            subscription = node.create_subscription(String, topic, lambda _: None, 10)
            with spinning(context, node) as executor:
                assert spin_until(executor, lambda: subscription.get_publisher_count() == 1,
                                  30.0)
                child.kill()
                killed_s = time.monotonic()
                assert spin_until(executor, lambda: subscription.get_publisher_count() == 0,
                                  15.0)
                dropped_after_s = time.monotonic() - killed_s
    finally:
        child.kill()
        child.wait(timeout=10)
    assert dropped_after_s < 8.0, dropped_after_s
