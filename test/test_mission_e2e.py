"""End to end: scripts' mission runner with every node a process, recorded, one planner killed."""
from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from mission_fixtures import small_scenario
import rclpy
from rclpy.parameter import Parameter

from pdf_planner.bag import read_bag
from pdf_planner.core.planning.planner import compile_kernels
from pdf_planner.nodes import topics
from pdf_planner.nodes.current_field import CurrentFieldNode
from pdf_planner.nodes.planner import PlannerNode
from pdf_planner.nodes.replay import Replay
from pdf_planner_msgs.msg import HeadingCommand
from ros_helpers import ros_context, spin_until, spinning

AUV_COUNT = 4
END_S = 1800.0
KILLED_AUV = 2


def planner_pid(scenario: Path, auv_id: int) -> int | None:
    """The pid of the planner process of auv_id started for this scenario, if running."""
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            command = (entry / 'cmdline').read_bytes().split(b'\0')
        except OSError:
            continue
        text = [part.decode(errors='replace') for part in command]
        if (any(part.endswith('/planner') for part in text)
                and f'auv_id:={auv_id}' in text and any(str(scenario.parent) in part
                                                        for part in text)):
            return int(entry.name)
    return None


class Mission(NamedTuple):
    """The run's output directory, the simulated time of the progress line at which one
    planner was killed, and what the runner printed."""

    out: Path
    killed_at_s: float
    output: str


@pytest.fixture(scope='module')
def mission(tmp_path_factory) -> Mission:
    """Run the short mission once for the module; SIGKILL one planner at its first progress
    line (lines 1 s apart: at this fleet's pace the mission ends within a few seconds)."""
    tmp_path = tmp_path_factory.mktemp('mission')
    scenario = small_scenario(tmp_path, auv_count=AUV_COUNT, end_s=END_S,
                              track_detection={'grid_cells': [64, 64]})
    out = tmp_path / 'run'
    environment = {**os.environ, 'XDG_CACHE_HOME': str(tmp_path / 'cache')}
    runner = subprocess.Popen(
        [sys.executable, '-m', 'pdf_planner.runner', '--scenario', str(scenario),
         '--out', str(out), '--step-deadline', '3', '--progress-period', '1',
         '--planners-per-process', '1'],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=environment)
    lines: list[str] = []
    killed_at_s = None
    assert runner.stdout is not None
    for line in runner.stdout:
        lines.append(line)
        t_sim = int(line.split('t_sim=')[1].split('/')[0]) if 't_sim=' in line else 0
        if killed_at_s is None and 0 < t_sim < END_S:
            pid = planner_pid(out / 'scenario.yaml', KILLED_AUV)
            assert pid is not None, 'planner process not found'
            os.kill(pid, signal.SIGKILL)
            killed_at_s = float(t_sim)
    assert runner.wait(timeout=300) == 0, ''.join(lines)
    assert killed_at_s is not None and killed_at_s < END_S - 200.0, ''.join(lines)
    return Mission(out, killed_at_s, ''.join(lines))


def test_short_mission_end_to_end_with_a_planner_killed(mission):
    out, killed_at_s, output = mission
    summary = json.loads((out / 'summary.json').read_text(encoding='utf-8'))
    assert summary['simulated_s'] == END_S
    assert summary['collision_count'] == 0, summary['collisions']
    assert summary['stale_planners_at_end'] == [KILLED_AUV]
    unanswered = summary['unanswered_steps']     # the killed planner's steps, nobody else's
    assert unanswered[KILLED_AUV] > 0 and sum(unanswered) == unanswered[KILLED_AUV]
    assert (f'without their planner\'s answer (it missed step_deadline_s and went stale): '
            f'AUV {KILLED_AUV} {unanswered[KILLED_AUV]}.') in output
    assert all(energy > 0.0 for energy in summary['energy_per_auv'])
    assert min(summary['min_auv_separation_m']) > 100.0
    for name in ['simulator', 'recorder', 'current_field', 'mixture_optimizer', 'planner_0']:
        log = (out / 'logs' / f'{name}.log').read_text(encoding='utf-8')
        assert log and 'XMLPARSER' not in log, name      # the runner's Fast DDS profile loads

    bag = out / 'bag'
    states = [message for topic, _, _, message in read_bag(bag, topics=['/fleet_state'])]
    assert [state.step for state in states] == list(range(int(END_S) + 1))
    assert not any(state.stale[KILLED_AUV] for state in states[:int(killed_at_s)])
    assert states[-1].stale[KILLED_AUV] and not any(states[-1].stale[:KILLED_AUV])
    for auv_id in range(AUV_COUNT):
        surge = np.array([state.surge_velocity[auv_id] for state in states[1:]])
        sway = np.array([state.sway_velocity[auv_id] for state in states[1:]])
        recomputed = float(np.sum(surge ** 2 + sway ** 2))
        assert math.isclose(states[-1].energy[auv_id], recomputed, rel_tol=0.03)
        assert math.isclose(summary['energy_per_auv'][auv_id], states[-1].energy[auv_id],
                            rel_tol=1e-9)
    headings = {}
    for topic, _, _, message in read_bag(bag):
        if topic.endswith('/heading_command'):
            headings.setdefault(message.auv_id, []).append(message.step)
    assert sorted(headings) == list(range(AUV_COUNT))
    assert headings[0] == list(range(int(END_S) + 1))
    assert len(headings[KILLED_AUV]) < END_S - 100

    typestore = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        for connection in reader.connections:
            typestore.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        topics = {connection.topic for connection in reader.connections}
        assert {'/fleet_state', '/goal_pdf', '/clock', '/current_model',
                '/auv_0/heading_command'} <= topics
        snapshots = [typestore.deserialize_cdr(raw, connection.msgtype)
                     for connection, _, raw in reader.messages()
                     if connection.topic == '/goal_pdf']
    assert len(snapshots) >= END_S / 60.0
    for snapshot in snapshots:
        assert math.isclose(float(np.sum(snapshot.weights)), 1.0, rel_tol=1e-9)


def test_the_bag_holds_the_scene_in_standard_types_that_rosbags_reads(mission):
    typestore = get_typestore(Stores.ROS2_JAZZY)     # common_interfaces, no definition needed
    scenes: dict[str, list] = {}
    with Reader(mission.out / 'bag') as reader:
        types = {connection.topic: connection.msgtype for connection in reader.connections}
        assert {topic: types.get(topic) for topic in (
            '/viz/fleet', '/viz/markers', '/viz/map', '/viz/goal_pdf', '/auv_0/fix',
                '/tf')} == {
            '/viz/fleet': 'geometry_msgs/msg/PoseArray',
            '/viz/markers': 'visualization_msgs/msg/MarkerArray',
            '/viz/map': 'visualization_msgs/msg/MarkerArray',
            '/viz/goal_pdf': 'nav_msgs/msg/OccupancyGrid',
            '/auv_0/fix': 'sensor_msgs/msg/NavSatFix',
            '/tf': 'tf2_msgs/msg/TFMessage'}
        for connection, log_time_ns, raw in reader.messages():
            if connection.topic.startswith(('/viz/', '/tf')) or connection.topic.endswith('/fix'):
                message = typestore.deserialize_cdr(raw, connection.msgtype)
                scenes.setdefault(connection.topic, []).append(message)
                header = (message.transforms[0].header if connection.topic == '/tf' else
                          message.markers[0].header if hasattr(message, 'markers') else
                          message.header)
                assert log_time_ns == header.stamp.sec * 10**9 + header.stamp.nanosec
    anchoring = yaml.safe_load((mission.out / 'bag' / 'metadata.yaml').read_text(
        encoding='utf-8'))['rosbag2_bagfile_information']['custom_data']
    poses = scenes['/viz/fleet']
    assert [pose_array.header.stamp.sec for pose_array in poses] == list(
        range(0, int(END_S) + 1, 10))                 # every 10 simulated s, from step 0
    assert all(pose_array.header.frame_id == 'map' and len(pose_array.poses) == AUV_COUNT
               for pose_array in poses)
    assert len(scenes['/viz/markers']) == len(poses) == len(scenes['/auv_0/fix'])
    assert len(scenes['/viz/goal_pdf']) >= END_S / 60.0
    assert scenes['/viz/map'][0].markers[0].ns == 'roi'
    for pose_array, transforms in zip(poses, scenes['/tf']):     # /tf: the same fleet
        assert [item.child_frame_id for item in transforms.transforms] == [
            f'auv_{auv_id}/base_link' for auv_id in range(AUV_COUNT)]
        assert [(item.transform.translation.x, item.transform.translation.y)
                for item in transforms.transforms] == [
            (pose.position.x, pose.position.y) for pose in pose_array.poses]
    commanded = [marker for marker in scenes['/viz/markers'][-1].markers
                 if marker.ns == 'heading_command']
    assert len(commanded[0].points) == 2 * AUV_COUNT          # the killed one's last command
    assert (anchoring['pdf_planner.origin_lon_deg'], anchoring['pdf_planner.origin_lat_deg']) \
        == ('-74.100000', '38.600000') and 'equirectangular' in anchoring[
            'pdf_planner.projection']
    layout = json.loads((Path(__file__).resolve().parents[1] / 'docs' / 'foxglove_layout.json')
                        .read_text(encoding='utf-8'))['configById']
    named = set(layout['3D!fleet']['topics']) | {layout['RawMessages!fleetstate']['topicPath']}
    assert named <= set(types)                      # every panel's topic is in the bag
    assert all(-74.1 < fix.longitude < -73.0 and 38.6 < fix.latitude < 39.4
               for fix in scenes['/auv_0/fix'])


def test_a_planner_fed_from_the_replayed_bag_reproduces_the_recorded_headings(mission):
    out = mission.out
    bag = out / 'bag'
    recorded = {message.step: message.heading_rad for topic, _, _, message
                in read_bag(bag, topics=['/auv_0/heading_command'])}
    cache_dir = out.parent / 'cache' / 'pdf_planner' / 'current_models'
    scenario = str(out / 'scenario.yaml')
    replayed: dict[int, float] = {}
    compile_kernels()        # as the planner executable does: no step waits for the loading
    with ros_context() as context:
        current = CurrentFieldNode(context=context, parameter_overrides=[
            Parameter('scenario', value=scenario), Parameter('cache_dir', value=str(cache_dir))])
        planner = PlannerNode(context=context, namespace='/auv_0', parameter_overrides=[
            Parameter('scenario', value=scenario), Parameter('auv_id', value=0)])
        listener = rclpy.create_node('heading_listener', context=context)
        listener.create_subscription(
            HeadingCommand, '/auv_0/heading_command',
            lambda message: replayed.__setitem__(message.step, message.heading_rad),
            topics.STEPPED)
        replay = Replay(context=context, parameter_overrides=[
            Parameter('bag', value=str(bag)), Parameter('rate', value=100.0),
            Parameter('topics', value=['/fleet_state', '/goal_pdf', '/obstacles']),
            Parameter('wait_for_subscribers', value=1)])
        player = threading.Thread(target=replay.play)
        try:
            with spinning(context, current, planner, listener) as executor:
                player.start()
                assert spin_until(executor, lambda: len(replayed) == len(recorded),
                                  timeout_s=120.0), sorted(set(recorded) - set(replayed))[:20]
                player.join()
        finally:
            replay.stop.set()          # a failed test's replay ends with it
            if player.ident is not None:
                player.join()
            replay.destroy_node()
    assert sorted(replayed) == sorted(recorded)
    np.testing.assert_allclose([replayed[step] for step in sorted(recorded)],
                               [recorded[step] for step in sorted(recorded)], atol=1e-12)
