"""Simulated time <-> builtin_interfaces/Time: one conversion, rounding carried into seconds."""
from __future__ import annotations

import pytest
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from pdf_planner.msgs.time import encode_clock, seconds_of, stamp_fields_of, stamp_of, stamp_of_ns


@pytest.mark.parametrize('time_s, sec, nanosec', [
    (0.0, 0, 0), (32400.0, 32400, 0), (12.25, 12, 250_000_000),
    (1.9999999996, 2, 0),                  # rounds to a whole second: carried
    (0.0000000004, 0, 0), (7.0000000006, 7, 1),
])
def test_stamps_round_to_the_nanosecond_and_carry(time_s, sec, nanosec):
    stamp = stamp_of(time_s)
    assert (stamp.sec, stamp.nanosec) == (sec, nanosec) == stamp_fields_of(time_s)
    assert seconds_of(stamp) == pytest.approx(time_s, abs=1e-9)
    assert encode_clock(stamp) == encode_clock(stamp_fields_of(time_s))


def test_nanoseconds_and_seconds_agree():
    stamp = stamp_of_ns(32_400_000_000_123)
    assert (stamp.sec, stamp.nanosec) == (32400, 123)
    assert stamp_of_ns(0) == stamp_of(0.0)


@pytest.mark.parametrize('time_s', [0.0, 1.5, 32400.0, 1e9 + 0.25])
def test_a_clock_payload_is_the_one_rclpy_serializes(time_s):
    stamp = stamp_of(time_s)
    assert encode_clock(stamp) == serialize_message(Clock(clock=stamp))
