"""Command line: P_t (eq. 8) of a scenario's mixture, both forms, and optionally its optimum."""
from __future__ import annotations

import argparse
import copy
import json
import sys
from typing import Any, Callable, Sequence

import numpy as np

from pdf_planner.core.coverage import FORMULAS, CoverageModel, monte_carlo_track_detection
from pdf_planner.core.mixture import MixtureSchedule
from pdf_planner.core.optimizer import OptimizerSettings, optimize_schedule
from pdf_planner.core.scenario import (
    ScenarioError, default_scenario_path, load_scenario, scenario_from_mapping)


def _bounded(kind: Callable[[str], Any], *, minimum: float,
             strict: bool = False) -> Callable[[str], Any]:
    """An argparse type: kind(text), finite, >= minimum (or > minimum when strict)."""
    def parse(text: str) -> Any:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected {kind.__name__}, got {text!r}') from None
        if not np.isfinite(value) or value < minimum or (strict and value == minimum):
            relation = '>' if strict else '>='
            raise argparse.ArgumentTypeError(f'must be {relation} {minimum:g}, got {text}')
        return value
    return parse


def build_parser() -> argparse.ArgumentParser:
    """The options; each one overrides a field of the scenario file."""
    parser = argparse.ArgumentParser(
        prog='coverage.sh',
        description='Print as JSON the track-detection probability P_t (paper eq. 8, exact '
                    'binomial and Poisson forms) of the time-varying Gaussian mixture of a '
                    'scenario at its collocation times; with --optimize, its optimized weights.')
    parser.add_argument('--mixture', metavar='FILE.yaml', default=str(default_scenario_path()),
                        help='scenario file (default: the paper mission)')
    parser.add_argument('--n', type=_bounded(int, minimum=1), help='sensor count (fleet.count)')
    parser.add_argument('--k', type=_bounded(int, minimum=1),
                        help='required detections (track_detection.required_detections)')
    parser.add_argument('--r', type=_bounded(float, minimum=0.0, strict=True),
                        help='sensor range [m] (fleet.fov_radius_m)')
    parser.add_argument('--duration', type=_bounded(float, minimum=0.0, strict=True),
                        help='track duration Delta T [s]')
    parser.add_argument('--headings', type=_bounded(int, minimum=1), help='heading samples')
    parser.add_argument('--speeds', type=_bounded(int, minimum=1), help='speed samples')
    parser.add_argument('--grid', type=_bounded(int, minimum=2), nargs=2, metavar=('NX', 'NY'),
                        help='density grid cells over W')
    parser.add_argument('--stride', type=_bounded(int, minimum=1),
                        help='target start points every STRIDE cells')
    parser.add_argument('--formula', choices=FORMULAS, help='form the optimizer maximizes')
    parser.add_argument('--time', type=_bounded(float, minimum=0.0), metavar='T',
                        help='evaluate one snapshot at time T [s] instead of every t_k')
    parser.add_argument('--monte-carlo', type=_bounded(int, minimum=1), metavar='TRIALS',
                        help='add a Monte Carlo estimate with this many trials per time')
    parser.add_argument('--optimize', action='store_true', help='optimize the weights (NLP 10-12)')
    parser.add_argument('--random-starts', type=_bounded(int, minimum=0),
                        help='random SLSQP starts per t_k')
    parser.add_argument('--max-change', type=_bounded(float, minimum=0.0, strict=True),
                        help='coupling: max weight change between collocation times')
    return parser


def _overridden(raw: dict[str, Any], options: argparse.Namespace) -> dict[str, Any]:
    """A copy of the raw scenario with the command-line values written into its fields."""
    raw = copy.deepcopy(raw)
    fields = {('fleet', 'count'): options.n, ('fleet', 'fov_radius_m'): options.r,
              ('track_detection', 'required_detections'): options.k,
              ('track_detection', 'track_duration_s'): options.duration,
              ('track_detection', 'heading_samples'): options.headings,
              ('track_detection', 'speed_samples'): options.speeds,
              ('track_detection', 'grid_cells'): options.grid,
              ('track_detection', 'start_stride'): options.stride,
              ('track_detection', 'formula'): options.formula,
              ('optimizer', 'random_starts'): options.random_starts,
              ('optimizer', 'max_weight_change_per_step'): options.max_change}
    for (section, field), value in fields.items():
        if value is not None:
            if not isinstance(raw.get(section), dict):
                raise ScenarioError(f'{section}: missing')
            raw[section][field] = value
    return raw


def evaluate(options: argparse.Namespace) -> dict[str, Any]:
    """Compute the report for parsed options."""
    base = load_scenario(options.mixture)
    scenario = scenario_from_mapping(_overridden(dict(base.raw), options), base.source_path)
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
