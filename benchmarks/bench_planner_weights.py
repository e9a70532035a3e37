"""Benchmark: the paper's w_f / w_E trade-off (Figs. 5-7) with kinematic AUVs and the core planner.

Twelve AUVs from the scenario's initial positions move at the fleet speed along their planners'
headings in the scenario's ground-truth ocean (no vehicle dynamics, no ROS), for the whole
mission. Printed per (w_f, w_E, cut-out): the eq.-3 energy per AUV, the time-averaged scaled
goal density A f*(x_j, t) at the AUVs (1 = uniform), the mean number of AUV pairs closer than
0.9 x 2r (overlapping FOVs), the smallest separation and obstacle clearance, local minima escaped.

Run with `source scripts/env.sh && python benchmarks/bench_planner_weights.py` (a few minutes).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from pdf_planner.core.geometry.polygons import ConvexPolygons
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.ocean.source import ocean_from_scenario
from pdf_planner.core.planning.planner import AuvPlanner
from pdf_planner.core.planning.potential import PeerIndex
from pdf_planner.core.scenario import default_scenario_path, load_scenario

CASES = [(1.0, 0.0, 'smooth'), (1.0, 1.0, 'smooth'), (1.0, 3.0, 'smooth'), (1.0, 10.0, 'smooth'),
         (1.0, 30.0, 'smooth'), (0.0, 1.0, 'smooth'), (1.0, 1.0, 'hard')]


def run(scenario, *, attraction_weight: float, energy_weight: float, cutout: str,
        step_s: float, snapshot_period_s: float) -> dict[str, float]:
    """One kinematic mission; the figures listed in the module docstring."""
    ocean = ocean_from_scenario(scenario)
    schedule = MixtureSchedule.from_scenario(scenario)
    polygons = [np.array(p, dtype=float) for p in scenario.settings.obstacles.polygons_m]
    obstacles = ConvexPolygons(polygons)
    positions = np.array(scenario.settings.fleet.initial_positions_m, dtype=float)
    count = len(positions)
    speed = float(scenario.settings.fleet.speed_mps)
    fov = float(scenario.settings.fleet.fov_radius_m)
    planners = []
    for auv_id in range(count):
        planner = AuvPlanner.from_scenario(scenario, auv_id=auv_id,
                                           attraction_weight=attraction_weight,
                                           energy_weight=energy_weight)
        planner = AuvPlanner(dataclasses.replace(planner.params, cutout=cutout),
                             planner.escape.params, scenario.roi, seed=scenario.seed,
                             auv_id=auv_id)
        planner.field.set_obstacles(polygons)
        planners.append(planner)
    area = scenario.roi.length_x_m * scenario.roi.length_y_m
    steps = int(round((scenario.time.end_s - scenario.time.start_s) / step_s))
    snapshot_every = max(int(round(snapshot_period_s / step_s)), 1)
    previous = positions.copy()
    figures = {'energy': 0.0, 'density': 0.0, 'overlaps': 0.0, 'separation': math.inf,
               'clearance': math.inf}
    everyone = np.arange(count)
    for k in range(steps):
        time_s = scenario.time.start_s + k * step_s
        if k % snapshot_every == 0:
            mixture = schedule.at(time_s)
            for planner in planners:
                planner.field.set_mixture(mixture)
        current = ocean.velocity(positions, time_s)
        moved = positions.copy()
        for j, planner in enumerate(planners):
            others = everyone != j
            heading = planner.step(positions[j], time_s, peers=PeerIndex(positions[others]),
                                   previous_peers=PeerIndex(previous[others]),
                                   current_mps=current[j]).heading_rad
            velocity = speed * np.array([math.cos(heading), math.sin(heading)])
            moved[j] = positions[j] + step_s * velocity
            figures['energy'] += float(np.sum((velocity - current[j]) ** 2)) * step_s / count
        previous, positions = positions, moved
        gaps = np.hypot(*(positions[:, None] - positions[None]).transpose(2, 0, 1))
        gaps[everyone, everyone] = math.inf
        figures['separation'] = min(figures['separation'], float(gaps.min()))
        figures['overlaps'] += float((gaps < 0.9 * 2.0 * fov).sum()) / 2.0 / steps
        figures['density'] += float(mixture.density(positions).mean()) * area / steps
        figures['clearance'] = min(figures['clearance'], min(
            float(obstacles.signed_distances(p)[0].min()) for p in positions))
    figures['traps'] = float(sum(len(planner.escape.traps) for planner in planners))
    return figures


def main() -> None:
    """Print the figures of every case."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--step-s', type=float, default=5.0, help='kinematic step [s]')
    parser.add_argument('--snapshot-period-s', type=float, default=600.0,
                        help='goal-PDF snapshot period [s]')
    arguments = parser.parse_args()
    scenario = load_scenario(default_scenario_path())
    print(f'{scenario.name}: kinematic AUVs, {arguments.step_s:g} s steps')
    for attraction_weight, energy_weight, cutout in CASES:
        start = time.perf_counter()
        figures = run(scenario, attraction_weight=attraction_weight,
                      energy_weight=energy_weight, cutout=cutout, step_s=arguments.step_s,
                      snapshot_period_s=arguments.snapshot_period_s)
        print(f'w_f = {attraction_weight:g}, w_E = {energy_weight:4g}, {cutout:6s}: '
              f'energy {figures["energy"]:.4g} m^2/s, mean A f* {figures["density"]:.3f}, '
              f'overlapping pairs {figures["overlaps"]:.2f}, min separation '
              f'{figures["separation"] / 1000:.2f} km, min clearance '
              f'{figures["clearance"] / 1000:.2f} km, traps {figures["traps"]:.0f} '
              f'({time.perf_counter() - start:.0f} s)', flush=True)


if __name__ == '__main__':
    main()
