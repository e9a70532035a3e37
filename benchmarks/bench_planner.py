"""Benchmark: microseconds per planner heading (eqs. 21-22) among 12 and among 1,000 AUVs.

Run with `source scripts/env.sh && python benchmarks/bench_planner.py`.
"""
from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.planning.planner import AuvPlanner
from pdf_planner.core.planning.potential import PeerIndex
from pdf_planner.core.scenario import default_scenario_path, load_scenario

TARGET_US = {12: 200.0, 1000: 2000.0}


def fleet_positions(scenario, count: int, rng: np.random.Generator) -> np.ndarray:
    """The paper's 12 initial positions, or count uniform positions in the ROI."""
    if count == 12:
        return np.array(scenario.settings.fleet.initial_positions_m, dtype=float)
    roi = scenario.roi
    return rng.uniform([0.0, 0.0], [roi.length_x_m, roi.length_y_m], size=(count, 2))


def time_headings(count: int, *, headings: int, repeats: int) -> dict[str, list[float]]:
    """Per-heading times [us] of the full step (peer indexes built) and of its parts."""
    scenario = load_scenario(default_scenario_path())
    rng = np.random.default_rng(scenario.seed)
    planner = AuvPlanner.from_scenario(scenario, auv_id=0)
    planner.field.set_mixture(MixtureSchedule.from_scenario(scenario).at(3600.0))
    planner.field.set_obstacles([np.array(p, dtype=float)
                                 for p in scenario.settings.obstacles.polygons_m])
    positions = fleet_positions(scenario, count, rng)
    previous = positions + rng.normal(0.0, 2.0, size=positions.shape)
    current = np.array([0.2, -0.1])
    results: dict[str, list[float]] = {'step with peer indexes': [], 'peer indexes': [],
                                       'potential terms': []}
    for _ in range(repeats):
        start = time.perf_counter()
        for k in range(headings):
            peers = PeerIndex(positions[1:])
            before = PeerIndex(previous[1:])
            planner.step(positions[0], float(k), peers=peers, previous_peers=before,
                         current_mps=current)
        results['step with peer indexes'].append((time.perf_counter() - start) / headings * 1e6)
        start = time.perf_counter()
        for _ in range(headings):
            PeerIndex(positions[1:])
            PeerIndex(previous[1:])
        results['peer indexes'].append((time.perf_counter() - start) / headings * 1e6)
        peers, before = PeerIndex(positions[1:]), PeerIndex(previous[1:])
        start = time.perf_counter()
        for _ in range(headings):
            planner.field.evaluate(positions[0], peers=peers, previous_peers=before,
                                   current_mps=current)
        results['potential terms'].append((time.perf_counter() - start) / headings * 1e6)
    return results


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--headings', type=int, default=5000, help='headings per repeat')
    parser.add_argument('--repeats', type=int, default=5, help='repeats (min and median shown)')
    arguments = parser.parse_args()
    for count in (12, 1000):
        results = time_headings(count, headings=arguments.headings, repeats=arguments.repeats)
        print(f'one AUV among {count} ({arguments.repeats} x {arguments.headings} headings):')
        for name, values in results.items():
            print(f'  {name:24s} min {min(values):8.1f} us   median '
                  f'{statistics.median(values):8.1f} us')
        best = min(results['step with peer indexes'])
        verdict = 'meets' if best < TARGET_US[count] else 'MISSES'
        print(f'  -> {best:.1f} us per heading {verdict} the {TARGET_US[count]:.0f} us target')


if __name__ == '__main__':
    main()
