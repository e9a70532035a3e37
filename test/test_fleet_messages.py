"""FleetState message <-> the fleet's arrays: round trip through CDR and refused lengths."""
from __future__ import annotations

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message

from pdf_planner.msgs.fleet import (FLOAT_FIELDS, LAYOUT, decode_fleet_arrays, decode_fleet_state,
                                    encode_fleet_payload, encode_fleet_state, fleet_payload)
from pdf_planner_msgs.msg import FleetState

COUNT = 4


def fleet_arguments() -> dict[str, object]:
    """encode_fleet_state's arguments for COUNT AUVs in random states."""
    rng = np.random.default_rng(3)
    return dict(
        stamp=Time(sec=9, nanosec=5), step=9, obstacles_known=2, auv_ids=np.arange(COUNT),
        positions_m=rng.uniform(0.0, 9e4, (COUNT, 2)),
        ground_velocity_mps=rng.normal(size=(COUNT, 2)),
        body_velocity_mps=rng.normal(size=(COUNT, 2)), headings_rad=rng.normal(size=COUNT),
        yaw_rate_radps=rng.normal(size=COUNT), energy=rng.uniform(0.0, 1e5, COUNT),
        active=np.array([True, False, True, True]), stale=np.array([False, False, True, False]))


def message() -> FleetState:
    return deserialize_message(encode_fleet_state(**fleet_arguments()), FleetState)


def test_the_values_handed_over_are_those_a_planner_decodes_and_keep_after_the_fleet_moves():
    arguments = fleet_arguments()
    arguments['auv_ids'] = np.arange(COUNT, dtype=np.uint32)
    fields = [values.copy() for pair in ('positions_m', 'ground_velocity_mps',
                                         'body_velocity_mps') for values in arguments[pair].T]
    fields += [arguments[name].copy() for name in ('headings_rad', 'yaw_rate_radps', 'energy')]
    handed = fleet_payload(stamp=arguments['stamp'], step=arguments['step'],
                           obstacles_known=arguments['obstacles_known'],
                           auv_ids=arguments['auv_ids'], fields=fields,
                           active=arguments['active'], stale=arguments['stale'])
    payload = encode_fleet_payload(handed)
    assert payload == encode_fleet_state(**arguments)
    decoded = decode_fleet_state(payload)
    for name, value, read in zip(handed._fields, handed, decoded):
        assert np.asarray(value).dtype == np.asarray(read).dtype, name
        np.testing.assert_array_equal(value, read, err_msg=name)
    arguments['active'][:] = False          # the simulator's next step, in place
    assert handed.active.tolist() == [True, False, True, True]


def test_arrays_survive_serialization_exactly():
    sent = message()
    received = deserialize_message(serialize_message(sent), FleetState)
    fleet = decode_fleet_arrays(received)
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
        decode_fleet_arrays(msg)


def test_an_empty_fleet_gives_empty_arrays():
    fleet = decode_fleet_arrays(FleetState())
    assert fleet.positions_m.shape == (0, 2) and fleet.active.shape == (0,)


def test_a_payload_read_without_rclpy_gives_the_same_arrays():
    sent = message()
    received = decode_fleet_state(serialize_message(sent))
    assert (received.stamp.sec, received.stamp.nanosec, received.step,
            received.obstacles_known) == (9, 5, 9, 2)
    direct, via_rclpy = decode_fleet_arrays(received), decode_fleet_arrays(sent)
    for field in ('auv_ids', 'positions_m', 'energy', 'active', 'stale'):
        np.testing.assert_array_equal(getattr(direct, field), getattr(via_rclpy, field))
    for name in FLOAT_FIELDS:
        np.testing.assert_array_equal(getattr(received, name), getattr(sent, name))


def test_the_layout_writes_what_rclpy_reads_for_any_fleet_size():
    """Sizes in turn and again: each payload from the plan its counts made (and kept)."""
    rng = np.random.default_rng(8)
    for count in (0, 1, 2, 3, 12, 100, 3, 0):
        values = {name: rng.normal(size=count) for name in FLOAT_FIELDS}
        values.update({'stamp.sec': 4, 'stamp.nanosec': 2, 'step': 2**40, 'obstacles_known': 1,
                       'auv_id': np.arange(count), 'active': rng.integers(0, 2, count) > 0,
                       'stale': rng.integers(0, 2, count) > 0})
        data = LAYOUT.encode(tuple(values[name] for name in LAYOUT.names))
        received = deserialize_message(data, FleetState)
        assert (received.step, received.stamp.sec, len(received.auv_id)) == (2**40, 4, count)
        for name in FLOAT_FIELDS:
            np.testing.assert_array_equal(getattr(received, name), values[name])
        assert list(received.active) == values['active'].tolist()
        decoded = dict(zip(LAYOUT.names, LAYOUT.decode(data)))
        np.testing.assert_array_equal(decoded['stale'], values['stale'])


@pytest.mark.parametrize('cut', [0, 10, 40, 100])
def test_a_truncated_payload_is_refused(cut):
    data = serialize_message(message())
    with pytest.raises(ValueError, match='FleetState: '):
        decode_fleet_state(data[:cut] if cut < 40 else data[:-cut])


def test_payloads_of_one_size_with_other_sequence_lengths_are_read_right():
    """The layout remembers where a payload's sequences lie by its size: a payload of that size
    with its items split differently among the sequences must still be read right."""
    def payload(xs, ys):
        values = {name: np.zeros(0) for name in LAYOUT.names}
        values.update({'stamp.sec': 1, 'stamp.nanosec': 0, 'step': 1, 'obstacles_known': 0,
                       'x': np.array(xs, dtype=float), 'y': np.array(ys, dtype=float)})
        return LAYOUT.encode(tuple(values[name] for name in LAYOUT.names))
    first, second = payload([1.0, 2.0, 3.0], [4.0]), payload([5.0], [6.0, 7.0, 8.0])
    assert len(first) == len(second)
    for _ in range(2):
        for data, xs, ys in ((first, [1.0, 2.0, 3.0], [4.0]), (second, [5.0], [6.0, 7.0, 8.0])):
            received = decode_fleet_state(data)
            assert received.x.tolist() == xs and received.y.tolist() == ys
            assert received.x.tolist() == deserialize_message(data, FleetState).x.tolist()


def test_the_simulators_payload_carries_every_array_it_is_given():
    rng = np.random.default_rng(5)
    arrays = {'positions_m': rng.uniform(0.0, 9e4, (COUNT, 2)),
              'ground_velocity_mps': rng.normal(size=(COUNT, 2)),
              'body_velocity_mps': rng.normal(size=(COUNT, 2)),
              'headings_rad': rng.normal(size=COUNT), 'yaw_rate_radps': rng.normal(size=COUNT),
              'energy': rng.uniform(0.0, 1e5, COUNT)}
    received = deserialize_message(encode_fleet_state(
        stamp=Time(sec=3, nanosec=7), step=3, obstacles_known=1, auv_ids=np.arange(COUNT)[::-1],
        active=np.array([True, True, False, True]), stale=np.array([False, True, False, False]),
        **arrays), FleetState)
    assert (received.stamp.sec, received.stamp.nanosec, received.step) == (3, 7, 3)
    assert list(received.auv_id) == [3, 2, 1, 0] and received.obstacles_known == 1
    columns = {'x': arrays['positions_m'][:, 0], 'y': arrays['positions_m'][:, 1],
               'ground_velocity_x': arrays['ground_velocity_mps'][:, 0],
               'ground_velocity_y': arrays['ground_velocity_mps'][:, 1],
               'surge_velocity': arrays['body_velocity_mps'][:, 0],
               'sway_velocity': arrays['body_velocity_mps'][:, 1],
               'heading_rad': arrays['headings_rad'], 'yaw_rate': arrays['yaw_rate_radps'],
               'energy': arrays['energy']}
    for name, values in columns.items():
        np.testing.assert_array_equal(getattr(received, name), values)
    assert list(received.active) == [True, True, False, True]
    assert list(received.stale) == [False, True, False, False]


def test_a_sequence_that_is_not_one_dimensional_is_refused_not_packed():
    values = {name: np.zeros(3) for name in LAYOUT.names}
    values.update({'stamp.sec': 1, 'stamp.nanosec': 0, 'step': 1, 'obstacles_known': 0,
                   'x': np.zeros((3, 2))})
    with pytest.raises(ValueError, match=r'FleetState: a sequence of shape \(3, 2\), not 1-D'):
        LAYOUT.encode(tuple(values[name] for name in LAYOUT.names))
