"""Command line: P_t (eq. 8) of a scenario's mixture, both forms, and optionally its optimum."""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any, Callable, Sequence

import numpy as np

from pdf_planner.core.detection.coverage import (FORMULAS, CoverageModel,
                                                 monte_carlo_track_detection)
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.detection.optimizer import optimize_schedule
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings
from pdf_planner.core.scenario import default_scenario_path, load_scenario


def _bounded(kind: Callable[[str], Any], *, minimum: float) -> Callable[[str], Any]:
    """An argparse type: kind(text), finite, >= minimum."""
    def parse(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected {kind.__name__}, got {text!r}') from None
        if not np.isfinite(value) or value < minimum:
            raise argparse.ArgumentTypeError(f'must be >= {minimum:g}, got {text}')
        return value
    return parse


def build_parser() -> argparse.ArgumentParser:
    """The options: the scenario and its --set overrides, as the mission runner takes them, and
    what to compute."""
    parser = argparse.ArgumentParser(
        prog='coverage.sh',
        description='Print as JSON the track-detection probability P_t (paper eq. 8, exact '
                    'binomial and Poisson forms) of the time-varying Gaussian mixture of a '
                    'scenario at its collocation times; with --optimize, its optimized weights.')
    parser.add_argument('--mixture', metavar='FILE.yaml', default=str(default_scenario_path()),
                        help='scenario file (default: the paper mission)')
    parser.add_argument('--set', dest='assignments', action='append', default=[],
                        metavar='KEY=VALUE', help='override a scenario field, e.g. '
                        'fleet.count=20 or track_detection.required_detections=2 (repeatable; '
                        'docs/scenario.md lists them)')
    parser.add_argument('--time', type=_bounded(float, minimum=0.0), metavar='T',
                        help='evaluate one snapshot at time T [s] instead of every t_k')
    parser.add_argument('--monte-carlo', type=_bounded(int, minimum=1), metavar='TRIALS',
                        help='add a Monte Carlo estimate with this many trials per time')
    parser.add_argument('--optimize', action='store_true', help='optimize the weights (NLP 10-12)')
    return parser


def evaluate(options: argparse.Namespace) -> dict[str, Any]:
    """Compute the report for parsed options."""
    scenario = load_scenario(options.mixture, options.assignments)
    schedule = MixtureSchedule.from_scenario(scenario)
    coverage = CoverageModel.from_scenario(scenario)
    times = [options.time] if options.time is not None else schedule.times_s.tolist()
    rng = np.random.default_rng(scenario.seed)
    report: dict[str, Any] = {
        'scenario': str(scenario.source_path), 'n': coverage.sensor_count,
        'k': coverage.required_detections, 'r_m': coverage.radius_m,
        'grid_cells': list(coverage.grid_cells), 'start_points': len(coverage.start_points),
        'kernels': len(coverage.kernel_weights), 'times_s': times, 'weights': [],
        'binomial': [], 'poisson': []}
    if options.monte_carlo:
        report.update(monte_carlo=[], monte_carlo_standard_error=[])
    for time_s in times:
        snapshot = schedule.at(time_s)
        phi = coverage.component_phi(snapshot)
        report['weights'].append(snapshot.weights.tolist())
        for formula in FORMULAS:
            report[formula].append(coverage.probability(phi, snapshot.weights, formula=formula))
        if options.monte_carlo:
            estimate, error = monte_carlo_track_detection(
                snapshot, track=coverage.track, radius_m=coverage.radius_m,
                sensor_count=coverage.sensor_count,
                required_detections=coverage.required_detections, trials=options.monte_carlo,
                rng=rng)
            report['monte_carlo'].append(estimate)
            report['monte_carlo_standard_error'].append(error)
    for formula in FORMULAS:
        report[f'{formula}_time_integrated'] = float(np.mean(report[formula]))
    if options.optimize:
        result = optimize_schedule(schedule, coverage,
                                   settings=OptimizerSettings.from_scenario(scenario), rng=rng)
        report['optimized'] = {
            'formula': coverage.formula, 'times_s': schedule.times_s.tolist(),
            'weights': result.schedule.weights.tolist(),
            'probability': result.optimized_probability.tolist(),
            'uniform_probability': result.uniform_probability.tolist(),
            'time_integrated': result.time_integrated_probability,
            'uniform_time_integrated': result.uniform_time_integrated_probability,
            'elapsed_s': result.elapsed_s}
    return report


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: print the JSON report, or an error naming the bad argument or field."""
    parser = build_parser()
    options = parser.parse_args(argv)
    try:
        report = evaluate(options)
    except ValueError as error:  # ScenarioError included: both name the bad field
        parser.exit(1, f'{parser.prog}: error: {error}\n')
    json.dump(report, sys.stdout, indent=2)
    sys.stdout.write('\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
