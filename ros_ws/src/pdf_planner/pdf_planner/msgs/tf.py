"""tf2_msgs/msg/TFMessage without tf2_msgs: its definition and its CDR, written by hand.

No tf2_msgs wheel exists for the PyPI install of Jazzy, so rclpy cannot publish /tf here; the
visualizer writes the fleet's transforms into the bag and the live view directly, where
Foxglove and any rosbag2 reader take them as tf2_msgs/msg/TFMessage. Encoding: CDR (XCDR1,
little endian) as rmw_fastrtps_cpp writes it (msgs.cdr's CdrWriter), padded to a multiple
of 4 bytes.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from pdf_planner.bag import message_definition
from pdf_planner.msgs.cdr import CdrWriter
from pdf_planner.msgs.scene import planar_poses

TF_TOPIC = '/tf'
TF_MESSAGE_TYPE = 'tf2_msgs/msg/TFMessage'
TF_MESSAGE_TEXT = 'geometry_msgs/TransformStamped[] transforms\n'
"""tf2_msgs/msg/TFMessage.msg of ROS 2 Jazzy."""


def tf_message_definition() -> str:
    """The ros2msg definition of TFMessage with its nested geometry_msgs types."""
    return message_definition(TF_MESSAGE_TYPE, root_text=TF_MESSAGE_TEXT)


def encode_tf_message(*, stamp_ns: int, parent_frame: str, child_frames: Sequence[str],
                      positions_m: np.ndarray, yaws_rad: np.ndarray) -> bytes:
    """The CDR of a TFMessage with one planar transform per child frame: parent -> child is a
    translation to (x, y, 0) [m] and a rotation by yaw [rad] about +z, all stamped stamp_ns."""
    positions = np.asarray(positions_m, dtype=float).reshape(-1, 2)
    yaws = np.asarray(yaws_rad, dtype=float).reshape(-1)
    if not len(child_frames) == len(positions) == len(yaws):
        raise ValueError(f'{len(child_frames)} child frames, {len(positions)} positions and '
                         f'{len(yaws)} yaws: expected one of each per transform')
    seconds, nanoseconds = divmod(int(stamp_ns), 1_000_000_000)
    writer = CdrWriter()
    writer.pack('I', len(child_frames))
    for child, pose in zip(child_frames, planar_poses(positions, yaws).tolist()):
        writer.header(seconds, nanoseconds, parent_frame)
        writer.string(child)
        writer.pack('d', *pose)         # translation and rotation: a Pose's seven values
    writer.align(4)
    return writer.done()
