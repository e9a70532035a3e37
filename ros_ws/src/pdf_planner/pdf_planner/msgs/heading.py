"""HeadingCommand payloads <-> values, and their batches, without a Python message object per
step (nodes.cdr)."""
from __future__ import annotations

import operator
from typing import Sequence

from builtin_interfaces.msg import Time

from pdf_planner.msgs.cdr import MessageLayout
from pdf_planner_msgs.msg import HeadingCommand, HeadingCommandBatch

LAYOUT = MessageLayout(HeadingCommand)

_COMMAND = tuple(LAYOUT.index(name) for name in ('auv_id', 'step', 'heading_rad', 'speed_mps'))


_ARGUMENTS = ('stamp.sec', 'stamp.nanosec', 'auv_id', 'step', 'heading_rad', 'speed_mps',
              'gradient_x', 'gradient_y', 'attraction_gradient_x', 'attraction_gradient_y',
              'obstacle_gradient_x', 'obstacle_gradient_y', 'repulsion_gradient_x',
              'repulsion_gradient_y', 'flow_gradient_x', 'flow_gradient_y', 'escaping')
if LAYOUT.names != _ARGUMENTS:
    raise ImportError(f'HeadingCommand.msg: fields {LAYOUT.names}, but the codec writes '
                      f'{_ARGUMENTS}')

ZERO_GRADIENT = (0.0, 0.0)


def encode_heading_command(*, stamp: Time, auv_id: int, step: int, heading_rad: float,
                           speed_mps: float, gradient: tuple[float, float],
                           attraction_gradient: tuple[float, float] = ZERO_GRADIENT,
                           obstacle_gradient: tuple[float, float] = ZERO_GRADIENT,
                           repulsion_gradient: tuple[float, float] = ZERO_GRADIENT,
                           flow_gradient: tuple[float, float] = ZERO_GRADIENT,
                           escaping: bool = False) -> bytes:
    """The CDR payload of a HeadingCommand, for Publisher.publish (gradients as (x, y); stamp
    anything with sec and nanosec)."""
    return encode_command(command_values(
        stamp.sec, stamp.nanosec, auv_id, step, heading_rad, speed_mps, gradient,
        attraction_gradient, obstacle_gradient, repulsion_gradient, flow_gradient, escaping))


def command_values(stamp_sec: int, stamp_nanosec: int, auv_id: int, step: int,
                   heading_rad: float, speed_mps: float, gradient: Sequence[float],
                   attraction_gradient: Sequence[float], obstacle_gradient: Sequence[float],
                   repulsion_gradient: Sequence[float], flow_gradient: Sequence[float],
                   escaping: bool) -> tuple:
    """A HeadingCommand's values in its fields' order, every argument by position: what a
    planner gives the simulator of its process (encode_command_batch), once per AUV and step,
    and encodes (encode_command) only to publish it."""
    return (stamp_sec, stamp_nanosec, auv_id, step, heading_rad, speed_mps, gradient[0],
            gradient[1], attraction_gradient[0], attraction_gradient[1], obstacle_gradient[0],
            obstacle_gradient[1], repulsion_gradient[0], repulsion_gradient[1],
            flow_gradient[0], flow_gradient[1], escaping)


def encode_command(values: tuple) -> bytes:
    """The CDR payload of a HeadingCommand of command_values."""
    return LAYOUT.encode(values)


def decode_heading_command(data: bytes) -> tuple[int, int, float, float]:
    """auv_id, step, heading_rad and speed_mps of a HeadingCommand payload.

    Raises:
        ValueError: if data is not a HeadingCommand's CDR payload.
    """
    values = LAYOUT.decode(data)
    return tuple(values[index] for index in _COMMAND)


BATCH_LAYOUT = MessageLayout(HeadingCommandBatch)


def encode_command_batch(*, stamp: Time, step: int, auv_ids: Sequence[int],
                         commands: Sequence[tuple]) -> bytes:
    """The CDR payload of a HeadingCommandBatch: the payloads of the HeadingCommands of one
    step (their command_values), each as encode_command writes it, back to back, with the AUV
    and the end of each; packed in one go."""
    size = LAYOUT.padded_bytes
    return BATCH_LAYOUT.encode_nested(
        (stamp.sec, stamp.nanosec, step, auv_ids, range(size, (len(commands) + 1) * size, size)),
        LAYOUT, commands)


def decode_command_batch(data: bytes) -> list[tuple[int, bytes]]:
    """(auv_id, HeadingCommand payload) of each command of a HeadingCommandBatch payload.

    Raises:
        ValueError: if data is not such a payload, or its ends do not divide its payloads.
    """
    *_, auv_ids, ends, payloads = BATCH_LAYOUT.decode(data)
    ends = ends.tolist()        # a dozen or so: Python is quicker than numpy for these checks
    starts = [0, *ends[:-1]]
    if len(ends) != len(auv_ids) or any(map(operator.lt, ends, starts)) \
            or (ends and ends[-1] != len(payloads)):
        raise ValueError(f'HeadingCommandBatch: {len(auv_ids)} AUVs, payload ends '
                         f'{ends} for {len(payloads)} bytes')
    joined = payloads.tobytes()
    return [(auv_id, joined[start:end])
            for auv_id, start, end in zip(auv_ids.tolist(), starts, ends)]
