"""Microseconds to encode and decode the lockstep's messages: the project's codec against
rosbags' typestore and rclpy's message objects, on FleetState (n AUVs) and HeadingCommand.

The planner decodes a FleetState and encodes a HeadingCommand each step; the simulator encodes
a FleetState and decodes n HeadingCommands (its critical path). Every codec is first checked to
read the same values from the project's payloads.
Usage: python benchmarks/bench_codec.py [--auvs 12]
"""
from __future__ import annotations

import argparse
import timeit
from pathlib import Path

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from pdf_planner.msgs.fleet import decode_fleet_state, encode_fleet_state
from pdf_planner.msgs.heading import decode_heading_command, encode_heading_command
from pdf_planner_msgs.msg import FleetState, HeadingCommand

MESSAGES = Path(__file__).resolve().parents[1] / 'ros_ws' / 'src' / 'pdf_planner_msgs' / 'msg'


def typestore():
    """rosbags' Jazzy typestore with pdf_planner_msgs registered from the .msg files."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(MESSAGES.glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(encoding='utf-8'),
                                        f'pdf_planner_msgs/msg/{path.stem}'))
    store.register(types)
    return store


def fleet_arrays(count: int) -> dict:
    """encode_fleet_state's arguments for count AUVs with random states."""
    rng = np.random.default_rng(1)
    return dict(stamp=Time(sec=1234, nanosec=500), step=1234, obstacles_known=2,
                auv_ids=np.arange(count), positions_m=rng.uniform(0, 9e4, (count, 2)),
                ground_velocity_mps=rng.normal(size=(count, 2)),
                body_velocity_mps=rng.normal(size=(count, 2)),
                headings_rad=rng.uniform(-3, 3, count), yaw_rate_radps=rng.normal(size=count),
                energy=rng.uniform(0, 1e5, count), active=np.ones(count, dtype=bool),
                stale=np.zeros(count, dtype=bool))


def microseconds(function, number: int = 2000) -> float:
    """Best of 5 repeats, per call [us]."""
    return min(timeit.repeat(function, number=number, repeat=5)) / number * 1e6


def main() -> None:
    """Check the codecs agree, then print the table."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--auvs', type=int, default=12)
    arguments = parser.parse_args()
    store = typestore()
    fleet = fleet_arrays(arguments.auvs)
    fleet_bytes = encode_fleet_state(**fleet)
    fleet_msg = deserialize_message(fleet_bytes, FleetState)
    fleet_store = store.deserialize_cdr(fleet_bytes, 'pdf_planner_msgs/msg/FleetState')
    ours = decode_fleet_state(fleet_bytes)
    for name in ('x', 'y', 'energy', 'auv_id', 'active'):     # the same values every way
        assert np.array_equal(np.asarray(getattr(fleet_msg, name)), getattr(ours, name))
        assert np.array_equal(getattr(fleet_store, name), getattr(ours, name))
    heading = dict(stamp=Time(sec=1234, nanosec=500), auv_id=3, step=1234, heading_rad=0.5,
                   speed_mps=2.0, gradient=(1e-4, -2e-4))
    heading_bytes = encode_heading_command(**heading)
    heading_msg = deserialize_message(heading_bytes, HeadingCommand)
    heading_store = store.deserialize_cdr(heading_bytes, 'pdf_planner_msgs/msg/HeadingCommand')
    assert decode_heading_command(heading_bytes) == (3, 1234, 0.5, 2.0)
    assert (heading_msg.heading_rad, heading_store.heading_rad) == (0.5, 0.5)
    heading_class = store.types['pdf_planner_msgs/msg/HeadingCommand']
    zero_terms = {f'{term}_gradient_{axis}': 0.0 for term in ('attraction', 'obstacle',
                                                              'repulsion', 'flow')
                  for axis in 'xy'} | {'escaping': False}
    fleet_class = store.types['pdf_planner_msgs/msg/FleetState']
    time_class = store.types['builtin_interfaces/msg/Time']

    def fleet_fields() -> dict:
        """FleetState's fields from the simulator's arrays."""
        positions, ground = fleet['positions_m'], fleet['ground_velocity_mps']
        body = fleet['body_velocity_mps']
        return dict(step=fleet['step'], obstacles_known=fleet['obstacles_known'],
                    auv_id=fleet['auv_ids'].astype(np.int32), x=positions[:, 0].copy(),
                    y=positions[:, 1].copy(), ground_velocity_x=ground[:, 0].copy(),
                    ground_velocity_y=ground[:, 1].copy(), surge_velocity=body[:, 0].copy(),
                    sway_velocity=body[:, 1].copy(), heading_rad=fleet['headings_rad'],
                    yaw_rate=fleet['yaw_rate_radps'], energy=fleet['energy'],
                    active=fleet['active'], stale=fleet['stale'])

    def rosbags_fleet() -> bytes:
        return store.serialize_cdr(fleet_class(stamp=time_class(sec=1234, nanosec=500),
                                               **fleet_fields()),
                                   'pdf_planner_msgs/msg/FleetState')

    def rclpy_fleet() -> bytes:
        fields = {name: value.tolist() if isinstance(value, np.ndarray) else value
                  for name, value in fleet_fields().items()}
        return serialize_message(FleetState(stamp=fleet['stamp'], **fields))

    assert decode_fleet_state(rosbags_fleet()).x.tolist() == fleet_msg.x.tolist()
    assert decode_fleet_state(rclpy_fleet()).energy.tolist() == fleet_msg.energy.tolist()
    rows = [
        ('FleetState encode', lambda: encode_fleet_state(**fleet), rosbags_fleet, rclpy_fleet),
        ('FleetState decode', lambda: decode_fleet_state(fleet_bytes),
         lambda: store.deserialize_cdr(fleet_bytes, 'pdf_planner_msgs/msg/FleetState'),
         lambda: deserialize_message(fleet_bytes, FleetState)),
        ('HeadingCommand encode', lambda: encode_heading_command(**heading),
         lambda: store.serialize_cdr(heading_class(
             stamp=time_class(sec=1234, nanosec=500), auv_id=3, step=1234, heading_rad=0.5,
             speed_mps=2.0, gradient_x=1e-4, gradient_y=-2e-4, **zero_terms),
             'pdf_planner_msgs/msg/HeadingCommand'),
         lambda: serialize_message(HeadingCommand(
             stamp=heading['stamp'], auv_id=3, step=1234, heading_rad=0.5, speed_mps=2.0,
             gradient_x=1e-4, gradient_y=-2e-4))),
        ('HeadingCommand decode', lambda: decode_heading_command(heading_bytes),
         lambda: store.deserialize_cdr(heading_bytes, 'pdf_planner_msgs/msg/HeadingCommand'),
         lambda: deserialize_message(heading_bytes, HeadingCommand)),
    ]
    print(f'{arguments.auvs} AUVs; microseconds per call (best of 5 x 2000); encoding builds the '
          'message from the values the node holds')
    print(f'{"":24s}{"pdf_planner.msgs":>18s}{"rosbags typestore":>19s}{"rclpy message":>15s}')
    for name, ours, rosbags, rclpy_message in rows:
        print(f'{name:24s}{microseconds(ours):18.1f}{microseconds(rosbags):19.1f}'
              f'{microseconds(rclpy_message):15.1f}')


if __name__ == '__main__':
    main()
