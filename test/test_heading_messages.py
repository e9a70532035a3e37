"""HeadingCommand payloads packed without a message object (nodes.cdr): exact against rclpy."""
from __future__ import annotations

import struct

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message

from pdf_planner.msgs.cdr import MessageLayout
from pdf_planner.msgs.heading import (LAYOUT, decode_command_batch, decode_heading_command,
                                      encode_command, encode_command_batch,
                                      encode_heading_command)
from pdf_planner_msgs.msg import HeadingCommand, HeadingCommandBatch, ObstacleMap


def random_command(rng: np.random.Generator) -> HeadingCommand:
    message = HeadingCommand(auv_id=int(rng.integers(0, 2**32)), step=int(rng.integers(0, 2**63)),
                             escaping=bool(rng.integers(0, 2)))
    message.stamp = Time(sec=int(rng.integers(-2**31, 2**31)), nanosec=int(rng.integers(0, 10**9)))
    for name in LAYOUT.names:
        if name not in ('stamp.sec', 'stamp.nanosec', 'auv_id', 'step', 'escaping'):
            setattr(message, name, float(rng.normal(0.0, 1e3)))
    return message


def values_of(message: HeadingCommand) -> tuple:
    return tuple(getattr(message.stamp, name.split('.')[1]) if name.startswith('stamp.')
                 else getattr(message, name) for name in LAYOUT.names)


def test_the_layout_reads_and_writes_what_rclpy_serializes():
    rng = np.random.default_rng(6)
    for _ in range(200):
        message = random_command(rng)
        assert LAYOUT.decode(serialize_message(message)) == values_of(message)
        assert deserialize_message(LAYOUT.encode(values_of(message)), HeadingCommand) == message
    assert LAYOUT.names[:4] == ('stamp.sec', 'stamp.nanosec', 'auv_id', 'step')
    assert len(serialize_message(message)) == len(LAYOUT.encode(values_of(message))) == 128
    assert LAYOUT.decode(serialize_message(message)[:125]) == values_of(message)   # unpadded


def test_a_big_endian_payload_is_read_too():
    message = random_command(np.random.default_rng(7))
    little = LAYOUT.encode(values_of(message))
    fields = struct.unpack_from(LAYOUT._little.format, little, 4)
    big = b'\x00\x00\x00\x00' + struct.pack(LAYOUT._big.format, *fields)
    assert LAYOUT.decode(big) == values_of(message)


def test_the_planner_payload_carries_its_command_and_gradients():
    data = encode_heading_command(stamp=Time(sec=12, nanosec=3), auv_id=4, step=12,
                                  heading_rad=0.5, speed_mps=2.0,
                                  gradient=np.array([1e-4, -2e-4]),
                                  obstacle_gradient=(3e-5, 0.0), escaping=True)
    message = deserialize_message(data, HeadingCommand)
    assert (message.auv_id, message.step) == (4, 12)
    assert (message.stamp.sec, message.stamp.nanosec) == (12, 3)
    assert (message.gradient_x, message.gradient_y, message.obstacle_gradient_x) == (
        1e-4, -2e-4, 3e-5)
    assert message.escaping and message.flow_gradient_x == 0.0
    assert decode_heading_command(data) == (4, 12, 0.5, 2.0)


@pytest.mark.parametrize('payload', [b'', b'\x00\x01\x00\x00' + bytes(120),
                                     b'\x00\x07\x00\x00' + bytes(124), b'garbage' * 30])
def test_a_malformed_payload_is_refused_with_its_size(payload):
    with pytest.raises(ValueError,
                       match=r'HeadingCommand: not a CDR payload of at least 125 bytes'):
        decode_heading_command(payload)


def test_a_message_with_a_sequence_of_messages_has_no_layout():
    with pytest.raises(TypeError, match=r'ObstacleMap.obstacles: UnboundedSequence is not a '
                                        r'primitive or a sequence of primitives'):
        MessageLayout(ObstacleMap)


def test_a_batch_holds_each_command_payload_as_published_and_rclpy_reads_it():
    rng = np.random.default_rng(3)
    commands = [random_command(rng) for _ in range(5)]
    payloads = [encode_command(values_of(command)) for command in commands]
    data = encode_command_batch(stamp=Time(sec=7, nanosec=5), step=42,
                                auv_ids=[4, 0, 9, 2, 7],
                                commands=[values_of(command) for command in commands])
    assert decode_command_batch(data) == list(zip([4, 0, 9, 2, 7], payloads))
    assert [deserialize_message(payload, HeadingCommand) for payload in payloads] == commands
    batch = deserialize_message(data, HeadingCommandBatch)
    assert (batch.stamp.sec, batch.stamp.nanosec, batch.step) == (7, 5, 42)
    assert list(batch.payload_ends) == np.cumsum([len(p) for p in payloads]).tolist()
    assert bytes(batch.payloads) == b''.join(payloads)
    assert decode_command_batch(encode_command_batch(stamp=Time(), step=0, auv_ids=[],
                                                     commands=[])) == []


def test_items_packed_in_one_call_are_the_payload_encode_writes_and_rclpy_reads():
    rng = np.random.default_rng(8)
    layout = MessageLayout(HeadingCommandBatch)
    for _ in range(50):
        count, size = (int(value) for value in rng.integers(0, 6, size=2))
        values = (int(rng.integers(-2**31, 2**31)), int(rng.integers(0, 10**9)),
                  int(rng.integers(0, 2**63)), rng.integers(0, 2**32, count).tolist(),
                  rng.integers(0, 2**32, count).tolist(), rng.bytes(size))
        packed = layout.encode_items(values)
        assert packed == layout.encode(values[:5] + (np.frombuffer(values[5], np.uint8),))
        batch = deserialize_message(packed, HeadingCommandBatch)
        assert (list(batch.auv_ids), list(batch.payload_ends), bytes(batch.payloads)) == \
            (values[3], values[4], values[5])


def test_a_batch_whose_ends_do_not_fit_its_payloads_is_refused():
    message = HeadingCommandBatch(auv_ids=[1, 2], payload_ends=[8, 4], payloads=bytes(8))
    with pytest.raises(ValueError, match='payload ends'):
        decode_command_batch(serialize_message(message))
    message = HeadingCommandBatch(auv_ids=[1], payload_ends=[9], payloads=bytes(8))
    with pytest.raises(ValueError, match='payload ends'):
        decode_command_batch(serialize_message(message))
