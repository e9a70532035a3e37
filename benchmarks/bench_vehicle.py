"""Microseconds per FleetDynamics.step, ObstacleSensor.update and CollisionMonitor.check."""
from __future__ import annotations

import argparse
import time

import numpy as np

from pdf_planner.core.scenario import Scenario, default_scenario_path, load_scenario
from pdf_planner.core.vehicle.sensing import CollisionMonitor, ObstacleSensor
from pdf_planner.core.vehicle.dynamics import FleetDynamics, VehicleParameters


def microseconds_per_step(params: VehicleParameters, *, count: int, steps: int) -> float:
    """Best of three timed runs of `steps` steps of `count` AUVs in a uniform cross current."""
    rng = np.random.default_rng(0)
    best = float('inf')
    for _ in range(3):
        fleet = FleetDynamics(params=params, positions_m=rng.uniform(0.0, 9e4, (count, 2)),
                              headings_rad=rng.uniform(-np.pi, np.pi, count), energy_weight=1.0)
        course = rng.uniform(-np.pi, np.pi, count)
        speed = np.full(count, 2.0)
        current = np.tile([0.1, 0.3], (count, 1))
        active = np.ones(count, dtype=bool)
        start = time.perf_counter()
        for _ in range(steps):
            fleet.step(course_cmd_rad=course, speed_cmd_mps=speed, current_mps=current,
                       dt_s=1.0, active=active)
        best = min(best, (time.perf_counter() - start) / steps * 1e6)
    return best


def sensing_microseconds(scenario: Scenario, *, count: int, calls: int) -> tuple[float, float]:
    """Best-of-three us per sensor update (nothing known before it) and per collision check."""
    rng = np.random.default_rng(1)
    positions = rng.uniform(0.0, 8e4, (calls, count, 2))
    active = np.ones(count, dtype=bool)
    sensing = checking = float('inf')
    for _ in range(3):
        sensors = [ObstacleSensor.from_scenario(scenario) for _ in positions]
        start = time.perf_counter()
        for sensor, frame in zip(sensors, positions):
            sensor.update(frame)
        sensing = min(sensing, (time.perf_counter() - start) / calls * 1e6)
        monitor = CollisionMonitor.from_scenario(scenario)
        start = time.perf_counter()
        for frame in positions:
            monitor.check(frame, active)
        checking = min(checking, (time.perf_counter() - start) / calls * 1e6)
    return sensing, checking


def main() -> None:
    """Print us/step and the implied time of the 9 h mission (32,400 steps)."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--steps', type=int, default=2000)
    args = parser.parse_args()
    scenario = load_scenario(default_scenario_path())
    params = VehicleParameters.from_scenario(scenario)
    print(f'sub-step {params.max_substep_s:g} s')
    for count in (12, 50, 200):
        us = microseconds_per_step(params, count=count, steps=args.steps)
        sensing, checking = sensing_microseconds(scenario, count=count, calls=args.steps // 4)
        print(f'{count:4d} AUVs: dynamics {us:7.1f} us/step (9 h mission {us * 32400 / 1e6:5.2f}'
              f' s), first sensing {sensing:7.1f} us, collisions {checking:7.1f} us')


if __name__ == '__main__':
    main()
