"""Bag writer figures: write and read throughput on paper-sized messages, loss on SIGKILL."""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from builtin_interfaces.msg import Time
from pdf_planner_msgs.msg import FleetState, HeadingCommand
from rclpy.serialization import serialize_message

from pdf_planner.bag import BagWriter, DEFAULT_CHUNK_SIZE_BYTES, iter_raw_messages, recover_bag

STEPS = 2000
FLEET = 12          # the paper's n


def step_payloads(step: int) -> list[tuple[str, bytes]]:
    """One lockstep step of the paper's mission: a fleet state and 12 heading commands."""
    stamp = Time(sec=step)
    ids = list(range(FLEET))
    zeros = [0.0] * FLEET
    state = FleetState(stamp=stamp, step=step, auv_id=ids, x=[1.0 * i for i in ids],
                       y=[2.0 * i for i in ids], ground_velocity_x=zeros, ground_velocity_y=zeros,
                       surge_velocity=zeros, sway_velocity=zeros, heading_rad=zeros,
                       yaw_rate=zeros, energy=zeros, active=[True] * FLEET,
                       stale=[False] * FLEET)
    payloads = [('/fleet_state', serialize_message(state))]
    payloads += [(f'/auv_{i}/heading_command', serialize_message(
        HeadingCommand(stamp=stamp, auv_id=i, step=step, heading_rad=0.1 * i)))
        for i in range(FLEET)]
    return payloads


def write(path: Path, steps: list[list[tuple[str, bytes]]], *, compression: str) -> float:
    start = time.perf_counter()
    with BagWriter(path, compression=compression) as writer:
        writer.add_topic('/fleet_state', 'pdf_planner_msgs/msg/FleetState')
        for i in range(FLEET):
            writer.add_topic(f'/auv_{i}/heading_command', 'pdf_planner_msgs/msg/HeadingCommand')
        for step, payloads in enumerate(steps):
            for topic, data in payloads:
                writer.write(topic, data, log_time_ns=step * 1_000_000_000)
    return time.perf_counter() - start


def main() -> None:
    steps = [step_payloads(step) for step in range(STEPS)]
    count = sum(len(payloads) for payloads in steps)
    size = sum(len(data) for payloads in steps for _, data in payloads)
    print(f'{STEPS} steps x {len(steps[0])} messages = {count} messages, {size / 1e6:.2f} MB CDR')
    for compression in ('none', 'lz4'):
        for trial in range(2):
            with tempfile.TemporaryDirectory() as directory:
                bag = Path(directory) / 'bag'
                seconds = write(bag, steps, compression=compression)
                mcap = next(bag.glob('*.mcap'))
                start = time.perf_counter()
                read = sum(1 for _ in iter_raw_messages(bag))
                read_seconds = time.perf_counter() - start
                print(f'{compression:>4} trial {trial}: write {count / seconds:,.0f} msg/s '
                      f'({size / seconds / 1e6:.1f} MB/s), file {mcap.stat().st_size / 1e6:.2f} '
                      f'MB, read {read / read_seconds:,.0f} msg/s')
    with tempfile.TemporaryDirectory() as directory:
        bag = Path(directory) / 'bag'
        write(bag, steps, compression='none')
        mcap = next(bag.glob('*.mcap'))
        data = mcap.read_bytes()
        (bag / 'metadata.yaml').unlink()
        mcap.write_bytes(data[:len(data) * 2 // 3])        # killed two thirds of the way
        report = recover_bag(bag)
        per_step = sum(len(d) + 31 for _, d in steps[0])
        print(f'MCAP cut at 2/3 of its bytes: recovered {report.message_count} of {count} '
              f'messages, discarded {report.discarded_bytes} B of partial records; with '
              f'{DEFAULT_CHUNK_SIZE_BYTES} B chunks a kill loses at most '
              f'{DEFAULT_CHUNK_SIZE_BYTES // per_step} steps or flush_period_s of wall time')


if __name__ == '__main__':
    main()
