"""FleetState message <-> the fleet's arrays, validating what is received."""
from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from builtin_interfaces.msg import Time

from pdf_planner.msgs.cdr import MessageLayout
from pdf_planner.msgs.time import Stamp
from pdf_planner_msgs.msg import FleetState

FLOAT_FIELDS = ('x', 'y', 'ground_velocity_x', 'ground_velocity_y', 'surge_velocity',
                'sway_velocity', 'heading_rad', 'yaw_rate', 'energy')
"""The float64[] fields of FleetState, one entry per AUV."""

LAYOUT = MessageLayout(FleetState)

_ARGUMENTS = ('stamp.sec', 'stamp.nanosec', 'step', 'obstacles_known', 'auv_id', 'x', 'y',
              'ground_velocity_x', 'ground_velocity_y', 'surge_velocity', 'sway_velocity',
              'heading_rad', 'yaw_rate', 'energy', 'active', 'stale')
if LAYOUT.names != _ARGUMENTS:
    raise ImportError(f'FleetState.msg: fields {LAYOUT.names}, but the codec writes '
                      f'{_ARGUMENTS}')


@dataclass(frozen=True)
class FleetArrays:
    """A FleetState's per-AUV fields as arrays, row i for AUV auv_ids[i]."""

    auv_ids: np.ndarray              # (N,) int
    positions_m: np.ndarray          # (N, 2) x, y [m]
    energy: np.ndarray               # (N,) eq. 3 with R = I [m^2/s]
    active: np.ndarray               # (N,) bool
    stale: np.ndarray                # (N,) bool: its planner missed a deadline


def encode_fleet_state(*, stamp: Time | Stamp, step: int, obstacles_known: int,
                       auv_ids: np.ndarray, positions_m: np.ndarray,
                       ground_velocity_mps: np.ndarray, body_velocity_mps: np.ndarray,
                       headings_rad: np.ndarray,
                       yaw_rate_radps: np.ndarray, energy: np.ndarray, active: np.ndarray,
                       stale: np.ndarray) -> bytes:
    """The CDR payload of a FleetState from (N,) and (N, 2) arrays of the fleet's state (no
    rclpy message object): fleet_payload's values, encoded."""
    return encode_fleet_payload(fleet_payload(
        stamp=stamp, step=step, obstacles_known=obstacles_known, auv_ids=auv_ids,
        fields=(*np.transpose(positions_m), *np.transpose(ground_velocity_mps),
                *np.transpose(body_velocity_mps), headings_rad, yaw_rate_radps, energy),
        active=active, stale=stale))


def fleet_payload(*, stamp: Time | Stamp, step: int, obstacles_known: int,
                  auv_ids: np.ndarray, fields: Sequence[np.ndarray], active: np.ndarray,
                  stale: np.ndarray) -> FleetPayload:
    """A FleetState's values as decode_fleet_state reads them from its payload, without one:
    fields are the arrays of FLOAT_FIELDS in order, new ones that the values keep
    (FleetDynamics.state_fields); active and stale are copied, since the fleet's change with
    the next step while a planner may keep a step queued; auv_ids as given (the simulator's
    never change). The planners of the simulator's process take a step so, with no payload to
    decode; encode_fleet_payload writes the payload of the same values."""
    return FleetPayload(stamp.sec, stamp.nanosec, int(step), int(obstacles_known), auv_ids,
                        *fields, np.array(active, dtype=np.bool_),
                        np.array(stale, dtype=np.bool_))


def encode_fleet_payload(values: FleetPayload) -> bytes:
    """The CDR payload of a FleetState's values (fleet_payload's, or decode_fleet_state's)."""
    return LAYOUT.encode(values)


def check_lengths(msg: FleetState | FleetPayload) -> int:
    """The number of vehicles of a FleetState; ValueError naming the field if the arrays'
    lengths differ."""
    count = len(msg.auv_id)
    for name in FLOAT_FIELDS + ('active', 'stale'):
        if len(getattr(msg, name)) != count:
            raise ValueError(f'FleetState.{name}: {len(getattr(msg, name))} entries for '
                             f'{count} auv_id entries')
    return count


def decode_fleet_arrays(msg: FleetState | FleetPayload) -> FleetArrays:
    """The arrays of a FleetState (or of decode_fleet_state's object); ValueError naming the field
    if the arrays' lengths differ."""
    count = check_lengths(msg)
    positions_m = np.empty((count, 2))
    positions_m[:, 0], positions_m[:, 1] = msg.x, msg.y
    return FleetArrays(
        auv_ids=np.asarray(msg.auv_id, dtype=np.int64), positions_m=positions_m,
        energy=np.asarray(msg.energy, dtype=float), active=np.asarray(msg.active, dtype=bool),
        stale=np.asarray(msg.stale, dtype=bool))


class FleetPayload(namedtuple('FleetPayload', [name.replace('.', '_') for name in LAYOUT.names])):
    """A FleetState read from its payload: its fields by name (stamp.sec as stamp_sec), the
    sequences numpy arrays (read-only views of the payload)."""

    __slots__ = ()

    @property
    def stamp(self) -> Stamp:
        """The stamp, as FleetState.stamp."""
        return Stamp(self.stamp_sec, self.stamp_nanosec)


def decode_fleet_state(data: bytes) -> FleetPayload:
    """A FleetState's CDR payload read without rclpy's message object (every planner, every
    step).

    Raises:
        ValueError: if data is not a FleetState's payload.
    """
    return FleetPayload._make(LAYOUT.decode(data))
