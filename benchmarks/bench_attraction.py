"""Attraction candidates side by side in one process: the report's metrics in seconds, not minutes.

Runs the mission's closed loop (bench_mission_floor.closed_loop: the core modules the nodes
call, no DDS) once per variant, each a list of scenario overrides, and prints the report's
table (pdf_planner.report: track detection in transit and on station, f* mass in the FOVs
and energy distance to f* beside n samples of f*, energy, safety) for all of them. The
optimized weights and the trained current come from the nodes' caches (computed if missing).
A 9 h paper mission takes about 30 s here against about 3 minutes through the ROS system,
whose figures (scripts/compare.sh) are the ones to report; the two agree closely.
With --draws N every variant runs N times, with fleet.sampling_draw 0 .. N-1 (a sampled
deployment's draws), and the table gives their mean and standard error (report.aggregate_draws).
Usage: python benchmarks/bench_attraction.py [--hours H] [--tracks-per-time N] [--draws N]
       --variant 'planner.attraction=paper' --variant 'planner.attraction=goals' ...
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from bench_mission_floor import SNAPSHOT_PERIOD_S, closed_loop
from pdf_planner.support.cache import cache_directory
from pdf_planner.core.detection.coverage import CoverageModel
from pdf_planner.core.ocean.network import (CurrentModel, TrainbrOptions, train_trainbr,
                                            training_cache_key, training_set)
from pdf_planner.core.evaluation.metrics import TurnStatistics, turn_statistics
from pdf_planner.core.simulation.mission import MissionSetup
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.ocean.source import ocean_from_scenario
from pdf_planner.core.detection.optimizer import optimize_schedule
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings
from pdf_planner.core.detection.results import cache_key, load_result, save_result
from pdf_planner.core.planning.planner import AuvPlanner
from pdf_planner.core.scenario import (Scenario, apply_overrides, default_scenario_path,
                                       load_scenario, scenario_from_mapping)
from pdf_planner.report import FINAL_WINDOW_S, RunData, run_metrics, write_table

RECORD_EVERY_STEPS = 10
"""Fleet states kept for the metrics (the report interpolates between them)."""


def optimized_schedule(scenario: Scenario) -> MixtureSchedule:
    """The mixture_optimizer node's solution: from its cache, or solved and cached."""
    schedule = MixtureSchedule.from_scenario(scenario)
    path = cache_directory('optimized_weights') / f'weights_{cache_key(scenario)}.npz'
    if path.is_file():
        return load_result(path, schedule).schedule
    result = optimize_schedule(schedule, CoverageModel.from_scenario(scenario),
                               settings=OptimizerSettings.from_scenario(scenario),
                               rng=np.random.default_rng(scenario.seed))
    save_result(result, path)
    return result.schedule


def current_model(scenario: Scenario) -> CurrentModel:
    """The current_field node's network: from its cache, or trained and cached."""
    path = cache_directory('current_models') / f'current_{training_cache_key(scenario)}.npz'
    if path.is_file():
        return CurrentModel.load(path)
    settings = scenario.settings.current
    inputs, targets = training_set(scenario, ocean_from_scenario(scenario), settings)
    model, _ = train_trainbr(inputs, targets, hidden_units=settings.hidden_units,
                             options=TrainbrOptions(max_epochs=settings.max_epochs),
                             seed=settings.init_seed, data_source='bench_attraction')
    model.save(path)
    return model


def run_variant(base: dict, assignments: list[str], *, source: Path,
                name: str | None = None) -> tuple[RunData, TurnStatistics, float]:
    """The closed loop of one variant, as the report's RunData, the turn statistics of its
    last FINAL_WINDOW_S and its wall seconds."""
    scenario = scenario_from_mapping(apply_overrides(base, assignments), source_path=source)
    schedule = optimized_schedule(scenario)
    setup = MissionSetup.from_scenario(
        scenario, goal_pdf=schedule.at(scenario.time.start_s))
    planners = [AuvPlanner.from_scenario(scenario, auv_id=auv) for auv in range(setup.auv_count)]
    began = time.perf_counter()
    steps = scenario.time.step_count
    trace: list = []
    record, collisions = closed_loop(
        setup, planners, schedule, current_model(scenario), steps=steps,
        step_s=scenario.time.step_s, record_every=RECORD_EVERY_STEPS, trace=trace,
        trace_from_step=max(0, steps - int(round(FINAL_WINDOW_S / scenario.time.step_s))))
    wall_s = time.perf_counter() - began
    turns = turn_statistics(*(np.array([entry[index] for entry in trace])
                              for index in range(5)))
    times = np.array([entry[0] for entry in record])
    starts = np.arange(scenario.time.start_s, scenario.time.end_s, SNAPSHOT_PERIOD_S)
    snapshots = [(start, start + SNAPSHOT_PERIOD_S, schedule.at(start), math.nan)
                 for start in starts]
    run = RunData(name=name or ' '.join(assignments) or 'scenario as is', path=source,
                  scenario=scenario,
                  summary={'collision_count': collisions,
                           'real_time_factor': (times[-1] - times[0]) / wall_s},
                  obstacles_m=setup.obstacle_polygons, times_s=times,
                  positions_m=np.array([entry[1] for entry in record]),
                  active=np.array([entry[2] for entry in record]),
                  energy=np.array([entry[3] for entry in record]), snapshots=snapshots,
                  current_model=None)
    return run, turns, wall_s


def main() -> None:
    """Run every variant and print the table."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--scenario', type=Path, default=default_scenario_path())
    parser.add_argument('--hours', type=float, default=None)
    parser.add_argument('--tracks-per-time', type=int, default=2000)
    parser.add_argument('--variant', action='append', default=[], metavar='"KEY=VALUE ..."',
                        help='scenario overrides of one run, space-separated (repeatable)')
    parser.add_argument('--draws', type=int, default=0,
                        help='run each variant with fleet.sampling_draw 0 .. N-1 (default: once '
                        'as it is)')
    arguments = parser.parse_args()
    base = dict(load_scenario(arguments.scenario).raw)
    if arguments.hours is not None:
        base['time'] = {**base['time'],
                        'end_s': base['time']['start_s'] + arguments.hours * 3600.0}
    rows, lines = [], []
    baselines: dict = {}
    runs = [(variant.split(), None) for variant in arguments.variant or ['']]
    if arguments.draws:
        runs = [(assignments + [f'fleet.sampling_draw={draw}'],
                 f'{" ".join(assignments) or "scenario as is"}_d{draw:02d}')
                for assignments, _ in runs for draw in range(arguments.draws)]
    for assignments, name in runs:
        run, turns, wall_s = run_variant(base, assignments, source=arguments.scenario,
                                         name=name)
        rows.append(run_metrics(run, tracks_per_time=arguments.tracks_per_time,
                                seed=run.scenario.seed, baselines=baselines))
        print(f'[bench] {run.name}: {wall_s:.1f} s for the closed loop', file=sys.stderr,
              flush=True)
        lines.append(f'{run.name}: turn rate {turns.mean_turn_rate_deg_s:.2f} deg/s, '
                     f'{100.0 * turns.fast_turn_fraction:.1f} % of steps > 10 deg/s, command '
                     f'changes > 90 deg {100.0 * turns.command_flip_fraction:.2f} % of steps '
                     f'({100.0 * turns.escaping_flip_fraction:.0f} % escaping), largest '
                     f'{turns.max_command_change_deg:.1f} deg; energy '
                     f'{rows[-1]["energy_total"]!r} m^2/s')
    out = Path('runs') / 'bench_attraction'
    out.mkdir(parents=True, exist_ok=True)
    print(write_table(rows, out))
    print('\n'.join(lines))


if __name__ == '__main__':
    main()
