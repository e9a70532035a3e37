"""The visualizer's scene messages packed by hand: the CDR that serialize_message writes for a
geometry_msgs/PoseArray, a visualization_msgs/MarkerArray of point markers and a
sensor_msgs/NavSatFix, without building their rclpy message objects.

The visualizer draws a scene every 10 simulated seconds, a few thousand in the paper's
mission; as message objects (a Point object per marker point, then serialize_message) they
were most of the recorder's process's work (docs/performance.md). Encoding: CDR (XCDR1, little
endian) as serialize_message writes it, with zeros where it leaves its padding as it found
it; tests read every encoder's payload back with deserialize_message and rosbags.
"""
from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np

from pdf_planner.msgs.cdr import CdrWriter

POSE_ARRAY_TYPE = 'geometry_msgs/msg/PoseArray'
MARKER_ARRAY_TYPE = 'visualization_msgs/msg/MarkerArray'
NAV_SAT_FIX_TYPE = 'sensor_msgs/msg/NavSatFix'


def planar_poses(positions_m: np.ndarray, yaws_rad: np.ndarray) -> np.ndarray:
    """(n, 7) geometry_msgs/Pose values of points at (x, y, 0) [m] turned by yaw about +z."""
    positions = np.asarray(positions_m, dtype=np.float64).reshape(-1, 2)
    half = 0.5 * np.asarray(yaws_rad, dtype=np.float64).reshape(-1)
    poses = np.zeros((len(positions), 7))
    poses[:, :2] = positions
    poses[:, 5] = np.sin(half)
    poses[:, 6] = np.cos(half)
    return poses


def encode_pose_array(*, stamp_sec: int, stamp_nanosec: int, frame_id: str,
                      positions_m: np.ndarray, yaws_rad: np.ndarray) -> bytes:
    """A PoseArray of planar poses (planar_poses)."""
    writer = CdrWriter()
    writer.header(stamp_sec, stamp_nanosec, frame_id)
    writer.array(planar_poses(positions_m, yaws_rad))
    return writer.done()


class PointMarker(NamedTuple):
    """A visualization_msgs/Marker of points in the header's frame, at the identity pose, added,
    every other field at its default."""

    namespace: str
    marker_type: int                  # Marker.LINE_LIST, Marker.SPHERE_LIST, ...
    scale: tuple[float, float, float]
    colour: tuple[float, float, float, float]       # r, g, b, a
    points_m: np.ndarray              # (k, 2) [m], at z = 0
    colours: np.ndarray | None = None     # (k, 4) r, g, b, a per point (None: none)


ADD = 0
"""visualization_msgs/Marker.ADD."""

IDENTITY_POSE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


def encode_marker_array(markers: Sequence[PointMarker], *, stamp_sec: int, stamp_nanosec: int,
                        frame_id: str) -> bytes:
    """A MarkerArray of these markers (id 0 each), all stamped alike in frame_id."""
    writer = CdrWriter()
    writer.pack('I', len(markers))
    for marker in markers:
        writer.header(stamp_sec, stamp_nanosec, frame_id)
        writer.string(marker.namespace)
        writer.pack('i', 0, marker.marker_type, ADD)
        writer.pack('d', *IDENTITY_POSE, *marker.scale)
        writer.pack('f', *marker.colour)
        writer.pack('i', 0)                         # lifetime
        writer.pack('I', 0)
        writer.pack('B', 0)                         # frame_locked
        points = np.asarray(marker.points_m, dtype=np.float64).reshape(-1, 2)
        writer.array(np.column_stack([points, np.zeros(len(points))]))
        writer.array(np.empty((0, 4), dtype=np.float32) if marker.colours is None
                     else np.asarray(marker.colours, dtype=np.float32).reshape(-1, 4))
        writer.string('')                           # texture_resource
        writer.header(0, 0, '')                     # texture: header, format, data
        writer.string('')
        writer.pack('I', 0)
        writer.pack('I', 0)                         # uv_coordinates
        writer.string('')                           # text
        writer.string('')                           # mesh_resource
        writer.string('')                           # mesh_file: filename, data
        writer.pack('I', 0)
        writer.pack('B', 0)                         # mesh_use_embedded_materials
    return writer.done()


COVARIANCE_TYPE_UNKNOWN = 0
"""sensor_msgs/NavSatFix.COVARIANCE_TYPE_UNKNOWN."""


def encode_nav_sat_fix(*, stamp_sec: int, stamp_nanosec: int, frame_id: str, status: int,
                       service: int, latitude_deg: float, longitude_deg: float,
                       altitude_m: float) -> bytes:
    """A NavSatFix of unknown covariance."""
    writer = CdrWriter()
    writer.header(stamp_sec, stamp_nanosec, frame_id)
    writer.pack('b', status)
    writer.pack('H', service)
    writer.pack('d', latitude_deg, longitude_deg, altitude_m, *([0.0] * 9))
    writer.pack('B', COVARIANCE_TYPE_UNKNOWN)
    return writer.done()
