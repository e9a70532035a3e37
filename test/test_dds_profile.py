"""The Fast DDS profile the mission runner gives every node: Fast DDS loads it, no error."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from pdf_planner.core.scenario import package_config_path
from pdf_planner.mission_runner import DDS_PROFILES_FILE, DDS_PROFILES_VARIABLE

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
