"""FleetState message <-> the fleet's arrays: round trip through CDR and refused lengths."""
from __future__ import annotations

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message

from pdf_planner.nodes.fleet_messages import FLOAT_FIELDS, fleet_from_msg, fleet_to_msg
from pdf_planner_msgs.msg import FleetState

COUNT = 4


def message() -> FleetState:
    rng = np.random.default_rng(3)
    return fleet_to_msg(
        stamp=Time(sec=9, nanosec=5), step=9, obstacles_known=2, auv_ids=np.arange(COUNT),
        positions_m=rng.uniform(0.0, 9e4, (COUNT, 2)),
        ground_velocity_mps=rng.normal(size=(COUNT, 2)),
        body_velocity_mps=rng.normal(size=(COUNT, 2)), headings_rad=rng.normal(size=COUNT),
        yaw_rate_radps=rng.normal(size=COUNT), energy=rng.uniform(0.0, 1e5, COUNT),
        active=np.array([True, False, True, True]), stale=np.array([False, False, True, False]))


def test_arrays_survive_serialization_exactly():
    sent = message()
    received = deserialize_message(serialize_message(sent), FleetState)
    fleet = fleet_from_msg(received)
    assert fleet.auv_ids.tolist() == list(range(COUNT))
    np.testing.assert_array_equal(fleet.positions_m, np.column_stack([sent.x, sent.y]))
    np.testing.assert_array_equal(fleet.energy, sent.energy)
    assert fleet.active.tolist() == [True, False, True, True]
    assert fleet.stale.tolist() == [False, False, True, False]
    for name in FLOAT_FIELDS:
        np.testing.assert_array_equal(getattr(received, name), getattr(sent, name))


@pytest.mark.parametrize('field', FLOAT_FIELDS + ('active', 'stale'))
def test_an_array_of_another_length_is_refused_by_name(field):
    msg = message()
    setattr(msg, field, getattr(msg, field)[:-1])
    with pytest.raises(ValueError, match=f'FleetState.{field}: 3 entries for 4 auv_id'):
        fleet_from_msg(msg)


def test_an_empty_fleet_gives_empty_arrays():
    fleet = fleet_from_msg(FleetState())
    assert fleet.positions_m.shape == (0, 2) and fleet.active.shape == (0,)
