"""Lockstep overhead of the middleware alone: a driver and N echo processes, per executor.

The driver publishes a FleetState of N vehicles, waits for one HeadingCommand from each of the
N echo processes (no planning in them), and repeats: the mission's step without its math.
Prints steps per second for the stock SingleThreadedExecutor and the EventsExecutor, measured
in the same run. Usage: python benchmarks/bench_lockstep.py [--auvs 12] [--steps 2000]
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time

import rclpy
from rclpy.executors import SingleThreadedExecutor

from pdf_planner.nodes import topics
from pdf_planner.nodes.executors import fast_executor
from pdf_planner_msgs.msg import FleetState, HeadingCommand

ECHO = '''
import sys, rclpy
from rclpy.executors import SingleThreadedExecutor
from pdf_planner.nodes import topics
from pdf_planner.nodes.executors import fast_executor
from pdf_planner_msgs.msg import FleetState, HeadingCommand
auv_id, kind = int(sys.argv[1]), sys.argv[2]
rclpy.init()
node = rclpy.create_node('echo', namespace=topics.auv_namespace(auv_id))
publisher = node.create_publisher(HeadingCommand, topics.HEADING_COMMAND, topics.STEPPED)
node.create_subscription(FleetState, topics.FLEET_STATE, lambda state: publisher.publish(
    HeadingCommand(auv_id=auv_id, step=state.step, speed_mps=2.0)), topics.STEPPED)
executor = fast_executor() if kind == 'events' else SingleThreadedExecutor()
executor.add_node(node)
try:
    while rclpy.ok():
        executor.spin_once(timeout_sec=0.1)
except Exception:
    pass
'''


def measure(kind: str, auvs: int, steps: int) -> float:
    """Steps per second of the lockstep with `kind` executors everywhere."""
    echoes = [subprocess.Popen([sys.executable, '-c', ECHO, str(auv), kind],
                               stderr=subprocess.DEVNULL) for auv in range(auvs)]
    node = rclpy.create_node('driver')
    answered: set[int] = set()
    step = [0]
    publisher = node.create_publisher(FleetState, topics.FLEET_STATE, topics.STEPPED)
    for auv in range(auvs):
        node.create_subscription(
            HeadingCommand, f'{topics.auv_namespace(auv)}/{topics.HEADING_COMMAND}',
            lambda command: answered.add(command.auv_id) if command.step == step[0] else None,
            topics.STEPPED)
    executor = fast_executor() if kind == 'events' else SingleThreadedExecutor()
    executor.add_node(node)
    ids = list(range(auvs))
    zeros = [0.0] * auvs
    while node.count_subscribers(topics.FLEET_STATE) < auvs or any(
            node.count_publishers(f'{topics.auv_namespace(auv)}/{topics.HEADING_COMMAND}') < 1
            for auv in range(auvs)):
        executor.spin_once(timeout_sec=0.1)
    began = time.perf_counter()
    for step[0] in range(steps):
        answered.clear()
        publisher.publish(FleetState(
            step=step[0], auv_id=ids, x=zeros, y=zeros, ground_velocity_x=zeros,
            ground_velocity_y=zeros, surge_velocity=zeros, sway_velocity=zeros,
            heading_rad=zeros, yaw_rate=zeros, energy=zeros, active=[True] * auvs,
            stale=[False] * auvs))
        while len(answered) < auvs:
            executor.spin_once(timeout_sec=1.0)
    rate = steps / (time.perf_counter() - began)
    executor.shutdown()
    node.destroy_node()
    for echo in echoes:
        echo.terminate()
        echo.wait()
    return rate


def main() -> None:
    """Print steps per second for both executors."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--auvs', type=int, default=12)
    parser.add_argument('--steps', type=int, default=2000)
    parser.add_argument('--only', choices=['single_threaded', 'events'], default=None,
                        help='measure one executor in this process (used internally)')
    arguments = parser.parse_args()
    if arguments.only:
        rclpy.init()
        print(measure(arguments.only, arguments.auvs, arguments.steps))
        rclpy.shutdown()
        return
    rates = {kind: float(subprocess.run(
        [sys.executable, __file__, '--auvs', str(arguments.auvs), '--steps',
         str(arguments.steps), '--only', kind], check=True, capture_output=True,
        text=True).stdout.split()[-1]) for kind in ('single_threaded', 'events')}
    for kind, rate in rates.items():
        print(f'{kind:16s} {rate:7.0f} steps/s  ({1e3 / rate:.2f} ms per step, '
              f'{arguments.auvs} echo processes)')
    print(f'events / single_threaded: {rates["events"] / rates["single_threaded"]:.2f}x')


if __name__ == '__main__':
    main()
