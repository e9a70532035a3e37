"""Benchmark of the reachable NLP (optimizer.reachability) and of the mission objective
(optimizer.objective: mission) beside the paper's NLP 10-12.

On the paper mission (m = 12, M = 18, n = 12 at 2 m/s) prints each solve's wall time, the
time-integrated P_t of f* (the objective of eq. 10) and of the fleet moving to it from the
deployment (core.reachability.mission_probability), the transport cost of each leg against its
budget V Delta t (core.reachability), and the weights over time. The reachable and the mission
solves include the paper's per-t_k sweep, whose solution is one of their candidates.
Usage: python benchmarks/bench_reachability.py [--scenario FILE] [--repeats N]
"""
from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from pdf_planner.core.detection.coverage import CoverageModel
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.detection.optimizer import optimize_schedule
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings
from pdf_planner.core.detection.results import OptimizationResult
from pdf_planner.core.detection.reachability import FleetStart, ReachableSet, mission_probability
from pdf_planner.core.scenario import default_scenario_path, load_scenario


def timed_solve(schedule: MixtureSchedule, coverage: CoverageModel, settings: OptimizerSettings,
                seed: int, repeats: int) -> tuple[OptimizationResult, list[float]]:
    """The last of repeats solves and the wall time of each [s]."""
    times = []
    for _ in range(repeats):
        began = time.perf_counter()
        result = optimize_schedule(schedule, coverage, settings=settings,
                                   rng=np.random.default_rng(seed))
        times.append(time.perf_counter() - began)
    return result, times


def describe(weights: np.ndarray) -> str:
    """The weights above 0.005 of one t_k, heaviest first (components numbered from 1)."""
    order = np.argsort(weights)[::-1]
    return ', '.join(f'w{index + 1}={weights[index]:.2f}' for index in order
                     if weights[index] > 0.005)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--scenario', default=str(default_scenario_path()))
    parser.add_argument('--repeats', type=int, default=3, help='timed solves of each NLP')
    options = parser.parse_args()
    scenario = load_scenario(options.scenario)
    schedule = MixtureSchedule.from_scenario(scenario)
    coverage = CoverageModel.from_scenario(scenario)
    start = FleetStart.from_scenario(scenario)
    paper_settings = dataclasses.replace(OptimizerSettings.from_scenario(scenario),
                                         reachable_from=None, mission_from=None)
    reachable_settings = dataclasses.replace(paper_settings, reachable_from=start)
    mission_settings = dataclasses.replace(paper_settings, mission_from=start)
    print(f'case: m = {schedule.component_count}, M = {schedule.collocation_count}, '
          f'n = {len(start.positions_m)} AUVs at {start.speed_mps:g} m/s, '
          f'{len(coverage.start_points)} start points x {len(coverage.kernel_weights)} tracks')
    began = time.perf_counter()
    reachable = ReachableSet(schedule, start,
                             max_weight_change=paper_settings.max_weight_change_per_step)
    print(f'reachable set (LP of {reachable.variable_count} variables, budgets by a first LP): '
          f'{time.perf_counter() - began:.2f} s; budget of the deployment leg '
          f'{reachable.budgets_km[0]:.2f} km (V (t_1 - t_0) = {reachable.allowances_km[0]:.2f} '
          f'km), of the others {reachable.budgets_km[1]:.2f} km')

    results = {}
    for label, settings in (('paper NLP', paper_settings), ('reachable NLP', reachable_settings),
                            ('mission objective', mission_settings)):
        result, times = timed_solve(schedule, coverage, settings, scenario.seed, options.repeats)
        results[label] = result
        costs = reachable.transport_costs_km(result.schedule.weights)
        print(f'{label}: solve best {min(times):.2f} s, median {np.median(times):.2f} s over '
              f'{len(times)} runs ({result.evaluations} evaluations); time-integrated P_t '
              f'{result.time_integrated_probability:.6f} (uniform weights '
              f'{result.uniform_time_integrated_probability:.6f}), of the fleet moving to '
              f'it {mission_probability(coverage, schedule, result.schedule.weights, start):.6f}'
              f'; transport cost / budget: '
              f'deployment leg {costs[0] / reachable.budgets_km[0]:.2f}, largest '
              f'{np.max(costs / reachable.budgets_km):.2f}, total {costs.sum():.1f} km')
    paper, reach = results['paper NLP'], results['reachable NLP']
    print(f'reachable / paper time-integrated P_t: '
          f'{reach.time_integrated_probability / paper.time_integrated_probability:.3f}')
    print('t_k [h]  P_t paper  P_t reachable  reachable weights')
    for index, time_s in enumerate(schedule.times_s):
        print(f'{time_s / 3600:6.1f}  {paper.optimized_probability[index]:9.6f}  '
              f'{reach.optimized_probability[index]:13.6f}  '
              f'{describe(reach.schedule.weights[index])}')
    for label in ('paper NLP', 'mission objective'):
        weights = results[label].schedule.weights
        print(f'{label} weights: {describe(weights[0])} at t_1 ... {describe(weights[-1])} at '
              f't_M')


if __name__ == '__main__':
    main()
