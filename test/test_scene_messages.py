"""The visualizer's scene messages packed by hand (msgs.scene): the messages rclpy builds."""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Pose, PoseArray, Quaternion, Vector3
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import NavSatFix, NavSatStatus
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from pdf_planner.msgs.scene import (MARKER_ARRAY_TYPE, NAV_SAT_FIX_TYPE, POSE_ARRAY_TYPE,
                                    PointMarker, encode_marker_array, encode_nav_sat_fix,
                                    encode_pose_array)

STORE = get_typestore(Stores.ROS2_JAZZY)


def as_rclpy_writes(message):
    """message as it comes back from its own CDR (its floats stored at their field's width)."""
    return deserialize_message(serialize_message(message), type(message))


def header(sec: int, nanosec: int, frame_id: str) -> Header:
    return Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame_id)


def test_a_pose_array_is_the_one_rclpy_writes():
    rng = np.random.default_rng(1)
    for count in (0, 1, 12):
        positions, yaws = rng.uniform(0.0, 9e4, (count, 2)), rng.uniform(-4.0, 4.0, count)
        payload = encode_pose_array(stamp_sec=3600, stamp_nanosec=250, frame_id='map',
                                    positions_m=positions, yaws_rad=yaws)
        expected = PoseArray(header=header(3600, 250, 'map'), poses=[
            Pose(position=Point(x=x, y=y), orientation=Quaternion(z=math.sin(0.5 * yaw),
                                                                  w=math.cos(0.5 * yaw)))
            for (x, y), yaw in zip(positions.tolist(), yaws.tolist())])
        assert deserialize_message(payload, PoseArray) == expected
        assert len(payload) == len(serialize_message(expected))
        read = STORE.deserialize_cdr(payload, POSE_ARRAY_TYPE)
        assert [pose.position.x for pose in read.poses] == positions[:, 0].tolist()


def test_a_marker_array_of_point_markers_is_the_one_rclpy_writes():
    rng = np.random.default_rng(2)
    points = rng.uniform(0.0, 9e4, (7, 2))
    colours = rng.uniform(0.0, 1.0, (7, 4))
    markers = [PointMarker('fov', Marker.SPHERE_LIST, (1e4, 1e4, 50.0), (0.0, 0.0, 0.0, 0.0),
                           points, colours),
               PointMarker('heading', Marker.LINE_LIST, (300.0, 0.0, 0.0), (0.1, 0.2, 0.3, 1.0),
                           points[:4]),
               PointMarker('é', Marker.LINE_LIST, (150.0, 0.0, 0.0), (0.9, 0.4, 0.0, 0.8),
                           np.empty((0, 2)))]
    payload = encode_marker_array(markers, stamp_sec=7, stamp_nanosec=999_999_999,
                                  frame_id='map')
    expected = MarkerArray(markers=[Marker(
        header=header(7, 999_999_999, 'map'), ns=marker.namespace, id=0,
        type=marker.marker_type, action=Marker.ADD, pose=Pose(orientation=Quaternion(w=1.0)),
        scale=Vector3(x=marker.scale[0], y=marker.scale[1], z=marker.scale[2]),
        color=ColorRGBA(r=marker.colour[0], g=marker.colour[1], b=marker.colour[2],
                        a=marker.colour[3]),
        points=[Point(x=x, y=y) for x, y in marker.points_m.tolist()],
        colors=[] if marker.colours is None else [
            ColorRGBA(r=r, g=g, b=b, a=a) for r, g, b, a in marker.colours.tolist()])
        for marker in markers])
    assert deserialize_message(payload, MarkerArray) == as_rclpy_writes(expected)
    assert len(payload) == len(serialize_message(expected))
    read = STORE.deserialize_cdr(payload, MARKER_ARRAY_TYPE)
    assert [marker.ns for marker in read.markers] == ['fov', 'heading', 'é']
    assert read.markers[1].points[3].y == points[3, 1] and read.markers[2].text == ''
    assert encode_marker_array([], stamp_sec=0, stamp_nanosec=0, frame_id='') == \
        serialize_message(MarkerArray())


def test_a_nav_sat_fix_is_the_one_rclpy_writes():
    for status in (NavSatStatus.STATUS_FIX, NavSatStatus.STATUS_NO_FIX):
        payload = encode_nav_sat_fix(
            stamp_sec=12, stamp_nanosec=5, frame_id='auv_11/base_link', status=status,
            service=NavSatStatus.SERVICE_GPS, latitude_deg=39.25, longitude_deg=-73.5,
            altitude_m=math.nan)
        read = deserialize_message(payload, NavSatFix)
        assert math.isnan(read.altitude)
        read.altitude = 0.0
        assert read == NavSatFix(
            header=header(12, 5, 'auv_11/base_link'),
            status=NavSatStatus(status=status, service=NavSatStatus.SERVICE_GPS),
            latitude=39.25, longitude=-73.5, altitude=0.0,
            position_covariance_type=NavSatFix.COVARIANCE_TYPE_UNKNOWN)
        assert len(payload) == len(serialize_message(read))
        assert STORE.deserialize_cdr(payload, NAV_SAT_FIX_TYPE).status.status == status
