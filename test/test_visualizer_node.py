"""visualizer node on a real rclpy executor: standard-type scenes every period of simulated
time, in the map frame, anchored on the Earth; a bad fleet state is skipped."""
from __future__ import annotations

import contextlib
import json
import math
import socket
import struct

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseArray
from nav_msgs.msg import OccupancyGrid
from rclpy.parameter import Parameter
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import NavSatFix
from visualization_msgs.msg import MarkerArray

from interface_samples import fleet_state
from pdf_planner.core.geometry.geodesy import GeoFrame
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.msgs.heading import encode_heading_command
from pdf_planner.msgs.mixture import encode_mixture
from pdf_planner.nodes import topics
from pdf_planner.nodes.visualizer import VisualizerNode
from pdf_planner_msgs.msg import ObstacleDetection, ObstacleMap
from planner_harness import POSITIONS, SCENARIO, Harness
from ros_helpers import ros_context, spin_until, spinning


def markers_by_namespace(array: MarkerArray) -> dict[str, list]:
    found: dict[str, list] = {}
    for marker in array.markers:
        found.setdefault(marker.ns, []).append(marker)
    return found


def test_scenes_come_every_period_with_the_fleet_its_fovs_obstacles_and_the_goal_pdf():
    with ros_context() as context:
        harness = Harness(context)
        visualizer = VisualizerNode(context=context, parameter_overrides=[
            Parameter('track_sample_s', value=10.0)])
        raw: list[tuple] = []
        visualizer.raw_sinks.append(lambda *message: raw.append(message))
        for auv_id, data in ((0, command(0, 1.0)), (1, b'\x00\x01\x00\x00'),
                             (2, command(5, -2.0)), (3, command(3, 0.5))):
            visualizer.on_recorded(f'/auv_{auv_id}/heading_command', data)
        visualizer.on_recorded('/auv_4/elsewhere', command(4, 0.0))
        listener = rclpy.create_node('scene_listener', context=context)
        received: dict[str, list] = {'poses': [], 'markers': [], 'map': [], 'grid': [],
                                     'fix': []}
        listener.create_subscription(PoseArray, topics.VIZ_FLEET, received['poses'].append, 10)
        listener.create_subscription(MarkerArray, topics.VIZ_MARKERS,
                                     received['markers'].append, 10)
        listener.create_subscription(MarkerArray, topics.VIZ_MAP, received['map'].append,
                                     topics.LATCHED)
        listener.create_subscription(OccupancyGrid, topics.VIZ_GOAL_PDF,
                                     received['grid'].append, topics.LATCHED_INPUT)
        listener.create_subscription(NavSatFix, '/auv_0/fix', received['fix'].append, 10)
        with spinning(context, harness, visualizer, listener) as executor:
            assert spin_until(executor, lambda: harness.fleet.get_subscription_count() > 0
                              and visualizer.count_subscribers(topics.VIZ_FLEET) > 0)
            mixture = MixtureSchedule.from_scenario(SCENARIO).at(0.0)
            harness.pdf.publish(encode_mixture(mixture, time_s=0.0, valid_until_s=60.0,
                                               stamp=Time(sec=0)))
            assert spin_until(executor, lambda: received['grid'])
            for step in range(25):
                harness.publish_step(step, obstacles_known=0)
                executor.spin_once(timeout_sec=0.01)
            assert spin_until(executor, lambda: len(received['poses']) == 3
                              and len(received['markers']) == 3 and len(received['fix']) == 3)
            harness.obstacles.publish(ObstacleMap(stamp=Time(sec=25), obstacles=[
                ObstacleDetection(stamp=Time(sec=25), obstacle_id=0, detected_by_auv_id=3,
                                  vertices_x=[0.0, 1.0, 1.0], vertices_y=[0.0, 0.0, 1.0])]))
            assert spin_until(executor, lambda: 0 in visualizer.sensed)
            ahead = MixtureSchedule.from_scenario(SCENARIO).at(30.0)    # published ahead: drawn
            harness.pdf.publish(encode_mixture(ahead, time_s=30.0,      # when the fleet is there
                                               valid_until_s=90.0, stamp=Time(sec=30)))
            assert spin_until(executor, lambda: visualizer.grids_ahead)
            assert not spin_until(executor, lambda: len(received['grid']) > 1, timeout_s=0.3)
            bad = fleet_state(30, [(0, math.nan, 8000.0)])
            harness.fleet.publish(bad)
            harness.publish_step(31, obstacles_known=1)
            assert spin_until(executor, lambda: len(received['poses']) == 4
                              and len(received['markers']) == 4 and len(received['map']) == 2
                              and len(received['grid']) == 2)
    assert [grid.header.stamp.sec for grid in received['grid']] == [0, 30]
    assert [pose_array.header.stamp.sec for pose_array in received['poses']] == [0, 10, 20, 31]
    first = received['poses'][0]
    assert first.header.frame_id == 'map' and len(first.poses) == len(POSITIONS)
    np.testing.assert_allclose([[pose.position.x, pose.position.y] for pose in first.poses],
                               POSITIONS)
    scene = markers_by_namespace(received['markers'][0])       # one marker each, whatever n
    (disks,), (arrows,), (commanded,) = scene['fov'], scene['heading'], scene['heading_command']
    assert len(disks.points) == len(disks.colors) == len(POSITIONS)
    assert disks.scale.x == 2.0 * SCENARIO.settings.fleet.fov_radius_m
    assert len(arrows.points) == 2 * len(POSITIONS)
    tips = [(point.x, point.y) for point in commanded.points[1::2]]   # AUVs 0 and 3 only: a
    np.testing.assert_allclose(tips, POSITIONS[[0, 3]] + 3000.0 * np.array(   # bad payload and
        [[math.cos(1.0), math.sin(1.0)], [math.cos(0.5), math.sin(0.5)]]))    # another's id not
    typestore = get_typestore(Stores.ROS2_JAZZY)
    assert [(topic, type_name, time_ns) for topic, type_name, _, _, time_ns in raw] == [
        ('/tf', 'tf2_msgs/msg/TFMessage', seconds * 10**9) for seconds in (0, 10, 20, 31)]
    transforms = typestore.deserialize_cdr(raw[0][3], 'tf2_msgs/msg/TFMessage').transforms
    assert [(item.header.frame_id, item.child_frame_id) for item in transforms] == [
        ('map', f'auv_{auv_id}/base_link') for auv_id in range(len(POSITIONS))]
    np.testing.assert_allclose([[item.transform.translation.x, item.transform.translation.y]
                                for item in transforms], POSITIONS)
    assert raw[0][2].startswith('geometry_msgs/TransformStamped[] transforms\n')
    (track,) = markers_by_namespace(received['markers'][-1])['track']
    assert len(track.points) == 2 * 3 * len(POSITIONS)    # points at 0, 10, 20, 31 s
    polygons = SCENARIO.settings.obstacles.polygons_m
    before, after = (markers_by_namespace(array) for array in received['map'])
    assert len(before['roi'][0].points) == 8 and not before['obstacles_sensed'][0].points
    assert len(before['obstacles_unsensed'][0].points) == 2 * sum(map(len, polygons))
    assert len(after['obstacles_sensed'][0].points) == 2 * len(polygons[0])
    grid = received['grid'][0]
    assert grid.header.frame_id == 'map' and grid.info.resolution == 1000.0
    assert len(grid.data) == grid.info.width * grid.info.height == 90 * 83
    assert max(grid.data) == 100 and min(grid.data) >= 0
    frame = GeoFrame.from_roi(SCENARIO.settings.roi)
    lon, lat = frame.to_geodetic_deg(8000.0 + 2.0 * 20, 8000.0)
    fix = received['fix'][2]
    assert fix.header.frame_id == 'auv_0/base_link' and fix.status.status == fix.status.STATUS_FIX
    assert (fix.longitude, fix.latitude) == (float(lon), float(lat))
    assert -74.1 < fix.longitude < -73.0 and 38.6 < fix.latitude < 39.4     # off New Jersey
    assert visualizer.scenes == 4


def command(auv_id: int, heading_rad: float) -> bytes:
    return encode_heading_command(stamp=Time(sec=0), auv_id=auv_id, step=0,
                                  heading_rad=heading_rad, speed_mps=2.0, gradient=(0.0, 0.0))


def data_frame(client, timeout_s: float = 0.5) -> bytes:
    """The first message-data frame (opcode 1) the client has been sent, b'' if none came
    within timeout_s."""
    while True:
        try:
            frame = client.recv(timeout=timeout_s)
        except TimeoutError:
            return b''
        if isinstance(frame, bytes) and frame[0] == 1:
            return frame


def advertised_channels(client, wanted: set[str]) -> dict[str, dict]:
    """The channels the server advertises to client, by topic, once wanted are among them."""
    advertised: dict[str, dict] = {}
    while not wanted <= set(advertised):
        frame = json.loads(client.recv(timeout=10))
        if frame['op'] == 'advertise':
            advertised.update({channel['topic']: channel for channel in frame['channels']})
    return advertised


@contextlib.contextmanager
def live_visualizer():
    """A visualizer serving its live view on a free port, fed by a harness, spinning, its first
    scene (step 0) drawn: yields (harness, visualizer, executor)."""
    with ros_context() as context:
        harness = Harness(context)
        visualizer = VisualizerNode(context=context, parameter_overrides=[
            Parameter('live_port', value=0)])
        with spinning(context, harness, visualizer) as executor:
            assert spin_until(executor, lambda: harness.fleet.get_subscription_count() > 0)
            harness.publish_step(0, obstacles_known=0)
            assert spin_until(executor, lambda: visualizer.scenes == 1)
            yield harness, visualizer, executor


def test_the_live_view_serves_the_scene_to_a_foxglove_websocket_client():
    from rclpy.serialization import deserialize_message
    from websockets.sync.client import connect
    with live_visualizer() as (harness, visualizer, executor):
        with connect(f'ws://127.0.0.1:{visualizer.live.port}',
                     subprotocols=['foxglove.sdk.v1'], open_timeout=10) as client:
            advertised = advertised_channels(
                client, {'/viz/fleet', '/viz/markers', '/auv_0/fix', '/tf'})
            fleet = advertised['/viz/fleet']
            assert (fleet['encoding'], fleet['schemaEncoding'], fleet['schemaName']) == (
                'cdr', 'ros2msg', 'geometry_msgs/msg/PoseArray')
            assert 'MSG: geometry_msgs/Pose' in fleet['schema']
            assert advertised['/tf']['schemaName'] == 'tf2_msgs/msg/TFMessage'
            client.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                {'id': 7, 'channelId': fleet['id']}]}))
            frame = b''
            for step in range(10, 300, 10):     # until the subscription has been taken
                harness.publish_step(step, obstacles_known=0)
                assert spin_until(executor, lambda: visualizer.scenes == step // 10 + 1)
                frame = data_frame(client)
                if frame:
                    break
    subscription, log_time_ns = struct.unpack_from('<IQ', frame, 1)
    poses = deserialize_message(frame[13:], PoseArray)
    assert subscription == 7 and log_time_ns % (10 * 10**9) == 0
    assert len(poses.poses) == len(POSITIONS) and poses.header.frame_id == 'map'


def test_the_live_view_listens_on_the_address_live_host_names():
    from websockets.sync.client import connect
    with ros_context() as context:
        visualizer = VisualizerNode(context=context, parameter_overrides=[
            Parameter('live_port', value=0), Parameter('live_host', value='127.0.0.2')])
        try:
            port = visualizer.live.port
            with connect(f'ws://127.0.0.2:{port}', subprotocols=['foxglove.sdk.v1'],
                         open_timeout=10) as client:
                assert json.loads(client.recv(timeout=10))['op'] == 'serverInfo'
            with pytest.raises(OSError):        # not on the default address
                with socket.create_connection(('127.0.0.1', port), timeout=2):
                    pass
        finally:
            visualizer.destroy_node()


def test_a_late_subscriber_gets_the_latest_map_at_once_and_only_new_scenes():
    """/viz/map is latched (published only when it changes): a client that subscribes after it
    was published gets its latest message at once; /viz/markers only its next scene."""
    from rclpy.serialization import deserialize_message
    from websockets.sync.client import connect
    with live_visualizer() as (harness, visualizer, executor):
        harness.obstacles.publish(ObstacleMap(stamp=Time(sec=5), obstacles=[
            ObstacleDetection(stamp=Time(sec=5), obstacle_id=0, detected_by_auv_id=1,
                              vertices_x=[0.0, 1.0, 1.0], vertices_y=[0.0, 0.0, 1.0])]))
        assert spin_until(executor, lambda: 0 in visualizer.sensed)
        harness.publish_step(10, obstacles_known=1)     # the map again, obstacle 0 sensed
        assert spin_until(executor, lambda: visualizer.scenes == 2)
        with connect(f'ws://127.0.0.1:{visualizer.live.port}',
                     subprotocols=['foxglove.sdk.v1'], open_timeout=10) as client:
            advertised = advertised_channels(client, {'/viz/map', '/viz/markers'})
            client.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                {'id': 1, 'channelId': advertised['/viz/map']['id']},
                {'id': 2, 'channelId': advertised['/viz/markers']['id']}]}))
            replayed = data_frame(client, timeout_s=10)
            unlatched = data_frame(client)          # the scenes of 0 and 10 s: none
            harness.publish_step(20, obstacles_known=1)
            assert spin_until(executor, lambda: visualizer.scenes == 3)
            scene = data_frame(client, timeout_s=10)
            after = data_frame(client)              # the map is unchanged: not sent again
    assert unlatched == b'' and after == b''
    assert replayed and struct.unpack_from('<IQ', replayed, 1) == (1, 10 * 10**9)
    assert scene and struct.unpack_from('<IQ', scene, 1) == (2, 20 * 10**9)
    shown = markers_by_namespace(deserialize_message(replayed[13:], MarkerArray))
    assert sorted(shown) == ['obstacles_sensed', 'obstacles_unsensed', 'roi']
    polygons = SCENARIO.settings.obstacles.polygons_m
    (sensed,), (unsensed,) = shown['obstacles_sensed'], shown['obstacles_unsensed']
    assert {(point.x, point.y) for point in sensed.points} == set(map(tuple, polygons[0]))
    assert len(unsensed.points) == 2 * sum(map(len, polygons[1:]))
    assert 'fov' in markers_by_namespace(deserialize_message(scene[13:], MarkerArray))
