"""Simulated time as builtin_interfaces/Time and back: the one conversion every node uses."""
from __future__ import annotations

import math
from typing import NamedTuple, Protocol

from builtin_interfaces.msg import Time
from rosgraph_msgs.msg import Clock

from pdf_planner.msgs.cdr import MessageLayout

NANOSECONDS = 1_000_000_000

CLOCK_LAYOUT = MessageLayout(Clock)


class Stamped(Protocol):
    """Anything with sec and nanosec (a Time, a decoded payload's stamp)."""

    sec: int
    nanosec: int


class Stamp(NamedTuple):
    """A builtin_interfaces/Time's fields, without building the rclpy message."""

    sec: int
    nanosec: int


def stamp_fields_of(time_s: float) -> Stamp:
    """stamp_of's fields, without the rclpy message (a few microseconds less: the simulator's
    messages of every step are encoded from these)."""
    seconds = math.floor(time_s)
    nanoseconds = int(round((time_s - seconds) * NANOSECONDS))
    if nanoseconds == NANOSECONDS:
        seconds, nanoseconds = seconds + 1, 0
    return Stamp(int(seconds), nanoseconds)


def stamp_of(time_s: float) -> Time:
    """The Time of time_s [s]: whole seconds, and the rest rounded to the nanosecond (carried
    into the seconds when it rounds to a whole one)."""
    seconds, nanoseconds = stamp_fields_of(time_s)
    return Time(sec=seconds, nanosec=nanoseconds)


def stamp_of_ns(nanoseconds: int) -> Time:
    """The Time of an integer number of nanoseconds."""
    seconds, rest = divmod(int(nanoseconds), NANOSECONDS)
    return Time(sec=seconds, nanosec=rest)


def seconds_of(stamp: Stamped) -> float:
    """A Time (or anything stamped like one) in seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


def encode_clock(stamp: Stamped) -> bytes:
    """The CDR payload of a rosgraph_msgs/Clock at stamp, for Publisher.publish (the simulator's
    every step, without a message object)."""
    return CLOCK_LAYOUT.encode((stamp.sec, stamp.nanosec))
