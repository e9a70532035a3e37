"""Report of recorded missions: metrics from the bags, comparison table, the paper figures."""
from __future__ import annotations

import argparse
import csv
import dataclasses
import hashlib
import json
import math
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import yaml

from pdf_planner.bag import bag_metadata, read_bag
from pdf_planner.core.detection.coverage import parse_track_detection
from pdf_planner.core.ocean.network import CurrentModel
from pdf_planner.core.vehicle.deployment import Deployment
from pdf_planner.core.evaluation.metrics import (FollowingGrid, TrackSet, detection_counts,
                                                 detection_probability_by_time, following,
                                                 mean_and_standard_error, min_obstacle_distance,
                                                 min_pairwise_distance, overlap_fraction,
                                                 sample_tracks, static_detection)
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.ocean.field import GriddedOcean
from pdf_planner.core.ocean.source import ocean_from_scenario
from pdf_planner.core.scenario import Scenario, ScenarioError, scenario_from_mapping
from pdf_planner.support.files import write_json_atomically
from pdf_planner.msgs.current import decode_current_model
from pdf_planner.msgs.fleet import decode_fleet_arrays
from pdf_planner.msgs.mixture import decode_mixture
from pdf_planner.msgs.time import seconds_of

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402  (after selecting the Agg backend)
from matplotlib.patches import Circle, Polygon  # noqa: E402

FIG5_TIMES_H = (0.2, 3.5, 6.5, 9.0)
"""Fig. 5 panels; a shorter run keeps those within it and fills evenly to its end."""

SAMPLE_PERIOD_S = 600.0
"""Coverage metrics (FOV mass, overlap) and track start times every 10 simulated minutes."""

DENSITY_CELL_M = 1000.0
"""Grid of the goal-PDF mass inside the FOVs."""

SAMPLED_FLEETS = 32
"""Random fleets drawn from f* at each sample time for the sampled level of the FOV mass and
of the energy distance."""

STATIC_DRAWS = 32
"""Fleets of n static sensors drawn from f*(x, t_0) by the sampled deployment's rule
(core.deployment, fleet.sampling_draw 0, 1, ...) for each run's static-sampled baseline: the
mean of their track detection, f* mass in the FOVs and energy distance, with its standard
error. Static sensors need no mission: their detection follows from their positions."""

DRAW_SUFFIX = re.compile(r'^(?P<group>.+)_d(?P<draw>\d+)$')
"""Runs named <group>_d<draw> (scripts/compare.sh's sampled deployments) are draws of one
comparison row: reported as their mean with its standard error."""

FINAL_WINDOW_S = 7200.0
"""The figures "on station" are averaged over the run's last 2 h (the whole of a shorter run):
crossing the paper's ROI at 2 m/s takes most of the 9 h."""

KM = 1000.0


@dataclass
class RunData:
    """What one recorded mission holds, as arrays."""

    name: str
    path: Path
    scenario: Scenario
    summary: dict[str, Any]
    obstacles_m: list[np.ndarray]
    times_s: np.ndarray            # (K,) simulated time of each FleetState [s]
    positions_m: np.ndarray        # (K, n, 2)
    active: np.ndarray             # (K, n) bool
    energy: np.ndarray             # (K, n) integral of |x_dot - v|^2 [m^2/s] (eq. 3, R = I)
    snapshots: list[tuple[float, float, GaussianMixture, float]]  # start, until, f*, P_t
    current_model: CurrentModel | None   # the eq.-20 network served (None: not in the bag)

    def snapshot_at(self, time_s: float) -> GaussianMixture:
        """The /goal_pdf snapshot valid at time_s (the first one before any)."""
        for start_s, until_s, mixture, _ in reversed(self.snapshots):
            if start_s <= time_s < until_s:
                return mixture
        return self.snapshots[0][2] if time_s < self.snapshots[0][0] else self.snapshots[-1][2]


def load_run(path: Path) -> RunData:
    """Read summary.json and the bag of a run directory."""
    summary_path = path / 'summary.json'
    if not summary_path.is_file():
        raise ScenarioError(f'{path}: no summary.json (not a mission output directory)')
    summary = json.loads(summary_path.read_text(encoding='utf-8'))
    bag = path / 'bag'
    info = bag_metadata(bag)
    text = info.scenario_text or (path / 'scenario.yaml').read_text(encoding='utf-8')
    scenario = scenario_from_mapping(yaml.safe_load(text))
    times, positions, active, energy = [], [], [], []
    snapshots = []
    current_model = None
    for message in read_bag(bag, ['/fleet_state', '/goal_pdf', '/current_model']):
        msg = message.message
        if message.topic == '/current_model':
            try:
                current_model = decode_current_model(msg)
            except ValueError as error:
                print(f'[report] {bag}: /current_model without a usable network ({error}); '
                      'Fig. 3 shows the ground truth only', file=sys.stderr)
            continue
        if message.topic == '/goal_pdf':
            snapshots.append((msg.time_s, msg.valid_until_s, decode_mixture(msg),
                              msg.track_detection_probability))
            continue
        try:
            fleet = decode_fleet_arrays(msg)
        except ValueError as error:
            raise ScenarioError(f'{bag}: /fleet_state step {msg.step}: {error}') from error
        by_id = np.argsort(fleet.auv_ids, kind='stable')
        times.append(seconds_of(msg.stamp))
        positions.append(fleet.positions_m[by_id])
        active.append(fleet.active[by_id])
        energy.append(fleet.energy[by_id])
    if len(times) < 2 or not snapshots:
        raise ScenarioError(f'{bag}: needs at least 2 /fleet_state and 1 /goal_pdf messages')
    order = np.argsort(times, kind='stable')
    times_s = np.asarray(times)[order]
    keep = np.concatenate([[True], np.diff(times_s) > 0.0])
    snapshots.sort(key=lambda entry: entry[0])
    return RunData(name=path.name, path=path, scenario=scenario, summary=summary,
                   obstacles_m=info.obstacles_m, times_s=times_s[keep],
                   positions_m=np.asarray(positions, dtype=float)[order][keep],
                   active=np.asarray(active, dtype=bool)[order][keep],
                   energy=np.asarray(energy, dtype=float)[order][keep], snapshots=snapshots,
                   current_model=current_model)


def sample_indices(run: RunData) -> np.ndarray:
    """Indices of the fleet states every SAMPLE_PERIOD_S, the last one included."""
    targets = np.arange(run.times_s[0], run.times_s[-1], SAMPLE_PERIOD_S)
    indices = np.searchsorted(run.times_s, targets)
    return np.unique(np.append(indices, len(run.times_s) - 1))


def mission_tracks(run: RunData, *, tracks_per_time: int, seed: int) -> TrackSet | None:
    """The Monte Carlo target tracks of a run: tracks_per_time for each start time every
    SAMPLE_PERIOD_S in [t_0, t_end - Delta T] (a track must end within the record), from the
    optimizer's f_T, f_V, f_theta and Delta T (track_detection section); None if the run is
    shorter than Delta T. They depend only on seed and the start times: runs of equal length
    share them (common random numbers)."""
    track, _ = parse_track_detection(run.scenario)
    last = run.times_s[-1] - track.duration_s
    if last < run.times_s[0]:
        return None
    starts = np.arange(run.times_s[0], last + 1e-6, SAMPLE_PERIOD_S)
    return sample_tracks(track, roi=run.scenario.roi, start_times_s=starts,
                         tracks_per_time=tracks_per_time, rng=np.random.default_rng(seed))


def track_detection(run: RunData,
                    tracks: TrackSet | None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """P(track detected by >= k sensors) by track start time, for the recorded network (r and k
    of the track_detection section)."""
    if tracks is None:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    settings = parse_track_detection(run.scenario)[1]
    counts = detection_counts(tracks, times_s=run.times_s, positions_m=run.positions_m,
                              radius_m=settings['radius_m'], active=run.active)
    return detection_probability_by_time(counts, tracks.start_times_s,
                                         required=settings['required_detections'])


def final_window(times_s: np.ndarray) -> np.ndarray:
    """Which of these sample times lie in the run's last FINAL_WINDOW_S."""
    return times_s >= times_s[-1] - FINAL_WINDOW_S


def static_baselines(run: RunData, tracks: TrackSet | None, *,
                     cache: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
    """Static sensors beside the run, on its tracks: held at the run's own start, and STATIC_DRAWS
    fleets drawn from its f*(x, t_0) as its scenario's sampled deployment would place them
    (mean and standard error of the draws' track detection, f* mass in the FOVs and energy
    distance over the last FINAL_WINDOW_S). Runs with the same f*, fleet and tracks share the
    draws through cache."""
    if tracks is None:
        return {}
    settings = parse_track_detection(run.scenario)[1]
    radius, required = settings['radius_m'], settings['required_detections']

    def detected(positions: np.ndarray) -> float:
        return float(static_detection(tracks, positions, radius_m=radius,
                                      required=required)[1].mean())

    start = run.positions_m[0][run.active[0]]
    sample_s = run.times_s[sample_indices(run)]
    snapshots = [run.snapshot_at(time_s) for time_s in sample_s[final_window(sample_s)]]
    goal_pdf = run.snapshot_at(run.times_s[0])
    deployment = dataclasses.replace(Deployment.from_scenario(run.scenario), count=len(start))
    digest = hashlib.sha256(repr((deployment.count, deployment.seed, deployment.clearance_m,
                                  deployment.separation_m, radius, required)).encode())
    for array in (*deployment.polygons, tracks.starts_m, tracks.velocities_mps,
                  tracks.start_times_s, *(array for mixture in [goal_pdf, *snapshots]
                                          for array in (mixture.means, mixture.covariances,
                                                        mixture.weights))):
        digest.update(np.ascontiguousarray(array).tobytes())
    cache = {} if cache is None else cache
    key = digest.hexdigest()
    if key not in cache:
        grids = [FollowingGrid(mixture, cell_m=DENSITY_CELL_M) for mixture in snapshots]
        draws = [deployment.sampled(goal_pdf, draw) for draw in range(STATIC_DRAWS)]
        values = np.array([(detected(fleet),
                            np.mean([grid.fov_mass(fleet, radius) for grid in grids]),
                            np.mean([grid.energy_distance(fleet) for grid in grids]))
                           for fleet in draws])
        cache[key] = {'static_sampled_draws': STATIC_DRAWS}
        for column, name in enumerate(('static_sampled_detection',
                                       'static_sampled_fov_pdf_mass_final',
                                       'static_sampled_energy_distance_final_m')):
            cache[key][name], cache[key][f'{name}_stderr'] = mean_and_standard_error(
                values[:, column])
    return {'static_start_detection': detected(start), **cache[key]}


def coverage_series(run: RunData, *, seed: int) -> dict[str, np.ndarray]:
    """Every SAMPLE_PERIOD_S: the goal-PDF mass inside the union of the FOVs, the energy
    distance to f* and each for n samples of f* (core.metrics.following), and the FOV overlap
    fraction; n is the number of active AUVs."""
    radius = parse_track_detection(run.scenario)[1]['radius_m']
    rng = np.random.default_rng(seed)
    indices = sample_indices(run)
    names = ('fov_mass', 'energy_distance_m', 'sampled_fov_mass', 'sampled_energy_distance_m',
             'sampled_fov_mass_stderr', 'sampled_energy_distance_m_stderr', 'fov_overlap')
    series: dict[str, list[float]] = {name: [] for name in names}
    for index in indices:
        alive = run.positions_m[index][run.active[index]]
        if not len(alive):
            for name in names:
                series[name].append(math.nan)
            continue
        sample = following(run.snapshot_at(run.times_s[index]), alive, radius_m=radius,
                           cell_m=DENSITY_CELL_M, draws=SAMPLED_FLEETS, rng=rng)
        series['fov_mass'].append(sample.fov_mass)
        series['energy_distance_m'].append(sample.energy_distance_m)
        for name, draws in (('sampled_fov_mass', sample.sampled_fov_masses),
                            ('sampled_energy_distance_m', sample.sampled_energy_distances_m)):
            mean, error = mean_and_standard_error(draws)
            series[name].append(mean)
            series[f'{name}_stderr'].append(error)
        series['fov_overlap'].append(overlap_fraction(alive, radius))
    return {'sample_s': run.times_s[indices],
            **{name: np.array(values) for name, values in series.items()}}


def _window_stderr(errors: np.ndarray) -> float | None:
    """Standard error of the mean of independent sample means with these standard errors."""
    finite = np.asarray(errors, dtype=float)
    finite = finite[np.isfinite(finite)]
    return float(np.sqrt(np.sum(finite ** 2)) / len(finite)) if len(finite) else None


def time_to_half_sampled(times_s: np.ndarray, masses: np.ndarray,
                         sampled: np.ndarray) -> float | None:
    """First sample time [s] at which the f* mass in the FOVs reaches half the sampled level,
    None if it never does."""
    reached = np.flatnonzero(masses >= 0.5 * sampled)
    return float(times_s[reached[0]]) if len(reached) else None


def _mean(values: np.ndarray) -> float | None:
    """Mean of the finite values, None if there are none."""
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    return float(finite.mean()) if len(finite) else None


def run_metrics(run: RunData, *, tracks_per_time: int, seed: int,
                baselines: dict[str, dict[str, Any]] | None = None) -> dict[str, Any]:
    """Every metric of one run (JSON-ready), with the series the figures need, and its static
    baselines (static_baselines; baselines: their cache, shared by the runs of a report)."""
    tracks = mission_tracks(run, tracks_per_time=tracks_per_time, seed=seed)
    starts, probabilities, errors = track_detection(run, tracks)
    coverage = coverage_series(run, seed=seed)
    sample_s = coverage['sample_s']
    final = final_window(sample_s)
    half_s = time_to_half_sampled(sample_s, coverage['fov_mass'], coverage['sampled_fov_mass'])
    on_station = starts >= (math.inf if half_s is None else half_s)
    final_energy = run.energy[-1] - run.energy[0]
    optimizer_pt = [entry[3] for entry in run.snapshots if math.isfinite(entry[3])]
    planner = run.scenario.settings.planner
    fleet = run.scenario.settings.fleet
    baseline = static_baselines(run, tracks, cache=baselines)
    return {
        'run': run.name,
        'draws': 1,
        'initial_positions': fleet.initial_positions,
        'sampling_draw': fleet.sampling_draw,
        'mode': planner.mode,
        'attraction': planner.attraction if planner.mode == 'pdf' else None,
        'attraction_weight': planner.attraction_weight,
        'energy_weight': planner.energy_weight,
        'simulated_h': float((run.times_s[-1] - run.times_s[0]) / 3600.0),
        'track_detection_mean': float(np.mean(probabilities)) if len(probabilities) else None,
        'track_detection_stderr': (float(np.sqrt(np.sum(errors ** 2)) / len(errors))
                                   if len(errors) else None),
        'track_detection_transit': _mean(probabilities[~on_station]),
        'track_detection_on_station': _mean(probabilities[on_station]),
        'time_to_half_sampled_h': None if half_s is None else (half_s - run.times_s[0]) / 3600.0,
        'optimizer_pt_mean': float(np.mean(optimizer_pt)) if optimizer_pt else None,
        'fov_pdf_mass_mean': _mean(coverage['fov_mass']),
        'fov_pdf_mass_final': _mean(coverage['fov_mass'][final]),
        'sampled_fov_pdf_mass_final': _mean(coverage['sampled_fov_mass'][final]),
        'sampled_fov_pdf_mass_final_stderr': _window_stderr(
            coverage['sampled_fov_mass_stderr'][final]),
        'energy_distance_final_m': _mean(coverage['energy_distance_m'][final]),
        'sampled_energy_distance_final_m': _mean(coverage['sampled_energy_distance_m'][final]),
        'sampled_energy_distance_final_m_stderr': _window_stderr(
            coverage['sampled_energy_distance_m_stderr'][final]),
        'fov_overlap_mean': _mean(coverage['fov_overlap']),
        'min_auv_separation_m': float(min_pairwise_distance(run.positions_m).min()),
        'min_obstacle_distance_m': float(min_obstacle_distance(run.positions_m,
                                                               run.obstacles_m).min()),
        'collisions': int(run.summary.get('collision_count', 0)),
        'inactive_at_end': int(np.count_nonzero(~run.active[-1])),
        'energy_per_auv': [float(value) for value in final_energy],
        'energy_total': float(final_energy.sum()),
        'real_time_factor': run.summary.get('real_time_factor'),
        **baseline,
        'gain_over_static_start': (None if not baseline or not len(probabilities) else
                                   float(np.mean(probabilities))
                                   - baseline['static_start_detection']),
        'gain_over_static_start_stderr': None,
        'series': {
            'track_start_s': starts.tolist(), 'track_detection': probabilities.tolist(),
            'track_detection_stderr': errors.tolist(),
            **{name: values.tolist() for name, values in coverage.items()}},
    }


def aggregate_draws(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows, each group of draws (runs named <group>_d<draw>, DRAW_SUFFIX) replaced by one
    row, in the place of its first draw: every number the mean over the draws, the detection's
    standard error that of the draws' mean, and the gain over the same sensors held static at
    their start with the standard error of its mean (the draws are paired); no series."""
    groups: dict[str, list[dict[str, Any]]] = {}
    order: list[str | int] = []
    for index, row in enumerate(rows):
        match = DRAW_SUFFIX.match(str(row['run']))
        if match is None:
            order.append(index)
            continue
        if match['group'] not in groups:
            order.append(match['group'])
        groups.setdefault(match['group'], []).append(row)
    result = []
    for entry in order:
        if isinstance(entry, int):
            result.append(rows[entry])
            continue
        draws = groups[entry]
        merged: dict[str, Any] = {}
        for key, value in draws[0].items():
            values = [row.get(key) for row in draws]
            numbers = [value for value in values
                       if isinstance(value, (int, float)) and not isinstance(value, bool)]
            if key == 'series':
                continue
            merged[key] = (float(np.mean(numbers)) if numbers and len(numbers) == len(values)
                           else value)
        for key, spread in (('track_detection_mean', 'track_detection_stderr'),
                            ('gain_over_static_start', 'gain_over_static_start_stderr')):
            values = [row.get(key) for row in draws]
            if all(value is not None for value in values):
                merged[key], merged[spread] = mean_and_standard_error(values)
        merged.update(run=entry, draws=len(draws), sampling_draw=None)
        result.append(merged)
    return result


TABLE_COLUMNS = (
    ('run', 'run', '{}'),
    ('draws', 'draws', '{:.0f}'),
    ('mode', 'mode', '{}'),
    ('attraction', 'attraction', '{}'),
    ('track_detection_mean', 'mean P(track detected)', '{:.3f}'),
    ('track_detection_stderr', '± s.e.', '{:.3f}'),
    ('static_start_detection', 'P, static at its start', '{:.3f}'),
    ('gain_over_static_start', 'gain over them', '{:+.3f}'),
    ('gain_over_static_start_stderr', '± s.e.', '{:.3f}'),
    ('static_sampled_detection', 'P, static sampled from its f*(x, t_0)', '{:.3f}'),
    ('static_sampled_detection_stderr', '± s.e.', '{:.3f}'),
    ('track_detection_transit', 'P, tracks in transit', '{:.3f}'),
    ('track_detection_on_station', 'P, tracks on station', '{:.3f}'),
    ('time_to_half_sampled_h', 'to half the sampled f* mass [h]', '{:.2f}'),
    ('optimizer_pt_mean', 'P_t of f* (optimizer)', '{:.3f}'),
    ('fov_pdf_mass_mean', 'f* mass in FOVs', '{:.3f}'),
    ('fov_pdf_mass_final', 'f* mass in FOVs, last 2 h', '{:.3f}'),
    ('sampled_fov_pdf_mass_final', 'same, n samples of f*', '{:.3f}'),
    ('static_sampled_fov_pdf_mass_final', 'same, static sampled', '{:.3f}'),
    ('static_sampled_fov_pdf_mass_final_stderr', '± s.e.', '{:.3f}'),
    ('energy_distance_final_m', 'energy distance to f*, last 2 h [km]', 'km'),
    ('sampled_energy_distance_final_m', 'same, n samples of f* [km]', 'km'),
    ('static_sampled_energy_distance_final_m', 'same, static sampled [km]', 'km'),
    ('static_sampled_energy_distance_final_m_stderr', '± s.e. [km]', 'km'),
    ('fov_overlap_mean', 'FOV overlap', '{:.3f}'),
    ('min_auv_separation_m', 'min AUV-AUV [km]', 'km'),
    ('min_obstacle_distance_m', 'min AUV-obstacle [km]', 'km'),
    ('collisions', 'collisions', '{}'),
    ('inactive_at_end', 'AUVs lost', '{}'),
    ('energy_total', 'energy, all AUVs [km^2/s]', 'energy'),
    ('real_time_factor', 'real-time factor', '{:.1f}'),
)


def _cell(value: Any, style: str) -> str:
    """One table cell."""
    if value is None:
        return 'n/a'
    if style == 'km':
        return f'{value / KM:.2f}'
    if style == 'energy':
        return f'{value / 1e6:.3f}'
    return style.format(value)


def write_table(rows: list[dict[str, Any]], out: Path) -> str:
    """metrics.csv (every run, draws included) and metrics.md (each group of draws as one row,
    aggregate_draws) in out; returns the markdown table."""
    with (out / 'metrics.csv').open('w', newline='', encoding='utf-8') as handle:
        writer = csv.writer(handle)
        writer.writerow([key for key, _, _ in TABLE_COLUMNS])
        for row in rows:
            writer.writerow(['' if row.get(key) is None else row[key]
                             for key, _, _ in TABLE_COLUMNS])
    lines = ['| ' + ' | '.join(title for _, title, _ in TABLE_COLUMNS) + ' |',
             '|' + '---|' * len(TABLE_COLUMNS)]
    for row in aggregate_draws(rows):
        lines.append('| ' + ' | '.join(_cell(row.get(key), style)
                                       for key, _, style in TABLE_COLUMNS) + ' |')
    table = '\n'.join(lines) + '\n'
    (out / 'metrics.md').write_text(table, encoding='utf-8')
    return table


def _roi_axes(axis: Any, scenario: Scenario, obstacles: list[np.ndarray]) -> None:
    """km axes over W with the obstacles as white squares."""
    roi = scenario.roi
    for polygon in obstacles:
        axis.add_patch(Polygon(polygon / KM, closed=True, facecolor='white', edgecolor='black',
                               linewidth=0.8, zorder=3))
    axis.set_xlim(0.0, roi.length_x_m / KM)
    axis.set_ylim(0.0, roi.length_y_m / KM)
    axis.set_aspect('equal')
    axis.set_xlabel('x (east) [km]')
    axis.set_ylabel('y (north) [km]')


def _pdf_image(axis: Any, mixture: GaussianMixture, scenario: Scenario) -> Any:
    """f* over W as an image [1/km^2]."""
    roi = scenario.roi
    _, _, density = mixture.grid(180, 165)
    return axis.imshow(density * KM * KM, origin='lower', cmap='viridis',
                       extent=(0, roi.length_x_m / KM, 0, roi.length_y_m / KM))


def figure_current(run: RunData, out: Path, *,
                   time_s: float = 0.0) -> tuple[Path, list[tuple[float, float, int]]]:
    """Fig. 3: the ocean current over the ROI: the ground truth, and beside it the eq.-20
    network the planners were served (from the bag's /current_model) with its error.

    On HF radar the data are drawn at their own cells (measured ones black, filled grey), and
    a third panel gives the network's RMS error over the measured cells of W at each data
    time of the mission, which is also returned as (time [s], RMS [m/s], cells)."""
    scenario = run.scenario
    roi = scenario.roi
    ocean = ocean_from_scenario(scenario)
    fields = [('HF radar' if isinstance(ocean, GriddedOcean) else 'ground truth',
               ocean.velocity)]
    if run.current_model is not None:
        fields.append((f'eq.-20 network (s = {run.current_model.hidden_units})',
                       run.current_model.predict))
    span_s = (scenario.time.start_s, scenario.time.end_s)
    fit_errors = (ocean.fit_error_by_time(run.current_model.predict, roi, span_s)
                  if isinstance(ocean, GriddedOcean) and run.current_model is not None else [])
    xs = np.linspace(0.0, roi.length_x_m, 19)
    ys = np.linspace(0.0, roi.length_y_m, 17)
    points = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    fine_x = np.linspace(0.0, roi.length_x_m, 91)
    fine_y = np.linspace(0.0, roi.length_y_m, 84)
    fine = np.stack(np.meshgrid(fine_x, fine_y), axis=-1).reshape(-1, 2)
    fine_velocity = [velocity(fine, time_s) for _, velocity in fields]
    speed_max = max(float(np.hypot(*v.T).max()) for v in fine_velocity)
    panels = len(fields) + (1 if fit_errors else 0)
    figure, axes = plt.subplots(1, panels, figsize=(7.5 * panels, 6.2), squeeze=False)
    for index, ((label, velocity), on_fine) in enumerate(zip(fields, fine_velocity)):
        axis = axes[0][index]
        image = axis.imshow(np.hypot(*on_fine.T).reshape(len(fine_y), len(fine_x)),
                            origin='lower', cmap='Blues', vmin=0.0, vmax=speed_max,
                            extent=(0, roi.length_x_m / KM, 0, roi.length_y_m / KM))
        if index == 0 and isinstance(ocean, GriddedOcean):
            _data_quiver(axis, ocean, roi, time_s)
        else:
            coarse = velocity(points, time_s).reshape(len(ys), len(xs), 2)
            axis.quiver(xs / KM, ys / KM, coarse[..., 0], coarse[..., 1], color='black',
                        scale=4.0, width=0.003)
        _roi_axes(axis, scenario, run.obstacles_m)
        axis.set_title(f'{label} at t = {time_s / 3600.0:g} h', fontsize=10)
    figure.colorbar(image, ax=list(axes[0][:len(fields)]), label='current speed [m/s]',
                    shrink=0.85)
    if fit_errors:
        axis = axes[0][-1]
        hours = [entry[0] / 3600.0 for entry in fit_errors]
        axis.plot(hours, [entry[1] for entry in fit_errors], marker='o', color='tab:red')
        axis.set_xlabel('data time [h]')
        axis.set_ylabel('RMS error over the measured cells of W [m/s]')
        axis.set_ylim(bottom=0.0)
        axis.grid(alpha=0.3)
        axis.set_title('the network against the HF-radar data, each hour', fontsize=10)
    source = scenario.settings.current.source
    if len(fields) == 2:
        error = np.hypot(*(fine_velocity[1] - fine_velocity[0]).T)
        figure.suptitle(f'{source} current and the network fit to it: RMS error '
                        f'{np.sqrt(np.mean(error ** 2)):.3f} m/s, max {error.max():.3f} m/s',
                        fontsize=11)
    else:
        figure.suptitle(f'{source} current (the bag carries no network)', fontsize=11)
    return _save(figure, out / 'fig3_current.png'), fit_errors


def _data_quiver(axis: Any, ocean: GriddedOcean, roi: Any, time_s: float) -> None:
    """The gridded data's own cells over W at the data time nearest time_s: measured cells
    black, filled ones grey."""
    index = int(np.argmin(np.abs(ocean.t_s - time_s)))
    xs, ys = np.meshgrid(ocean.x_m, ocean.y_m)
    cells = np.stack([xs, ys], axis=-1)
    over_w = roi.contains(cells)
    velocity = ocean.velocity(cells.reshape(-1, 2), float(ocean.t_s[index])).reshape(
        *xs.shape, 2)
    for chosen, colour in ((over_w & ocean.valid[index], 'black'),
                           (over_w & ~ocean.valid[index], 'grey')):
        axis.quiver(xs[chosen] / KM, ys[chosen] / KM, velocity[chosen][:, 0],
                    velocity[chosen][:, 1], color=colour, scale=4.0, width=0.003)


def figure_pdf_time_s(run: RunData) -> float:
    """The time of Fig. 4: 2 h, as in the paper, or the run's end if it ends sooner."""
    return min(7200.0, float(run.times_s[-1]))


def figure_pdf(run: RunData, out: Path) -> Path:
    """Fig. 4: the goal PDF f*(x, t) at figure_pdf_time_s."""
    time_s = figure_pdf_time_s(run)
    figure, axis = plt.subplots(figsize=(7.5, 6.2))
    image = _pdf_image(axis, run.snapshot_at(time_s), run.scenario)
    _roi_axes(axis, run.scenario, run.obstacles_m)
    figure.colorbar(image, ax=axis, label='f*(x, t) [1/km²]', shrink=0.85)
    axis.set_title(f'Gaussian-mixture goal PDF at t = {time_s / 3600.0:.2f} h')
    return _save(figure, out / 'fig4_pdf.png')


def fig5_times(end_s: float) -> list[float]:
    """Fig. 5's 0.2, 3.5, 6.5, 9 h, those beyond the run replaced by even steps to its end."""
    inside = [hours * 3600.0 for hours in FIG5_TIMES_H if hours * 3600.0 <= end_s]
    if len(inside) == len(FIG5_TIMES_H):
        return inside
    first = min(FIG5_TIMES_H[0] * 3600.0, end_s)
    return list(np.linspace(first, end_s, len(FIG5_TIMES_H)))


def figure_positions(run: RunData, out: Path) -> Path:
    """Fig. 5: AUVs (triangles) with FOV circles and obstacles over f* at four times."""
    radius = parse_track_detection(run.scenario)[1]['radius_m']
    figure, axes = plt.subplots(2, 2, figsize=(11, 9.5))
    image = None
    for axis, time_s in zip(axes.ravel(), fig5_times(float(run.times_s[-1]))):
        index = int(np.clip(np.searchsorted(run.times_s, time_s), 0, len(run.times_s) - 1))
        image = _pdf_image(axis, run.snapshot_at(run.times_s[index]), run.scenario)
        _roi_axes(axis, run.scenario, run.obstacles_m)
        positions = run.positions_m[index] / KM
        for point, alive in zip(positions, run.active[index]):
            axis.add_patch(Circle(point, radius / KM, fill=False, color='white' if alive
                                  else 'red', linewidth=1.0, zorder=4))
        axis.scatter(positions[:, 0], positions[:, 1], marker='^', s=36, c='red',
                     edgecolors='white', linewidths=0.6, zorder=5)
        axis.set_title(f't = {run.times_s[index] / 3600.0:.2f} h')
    figure.colorbar(image, ax=axes, label='f*(x, t) [1/km²]', shrink=0.6)
    figure.suptitle(f'{run.name}: AUVs (triangles), FOVs (r = {radius / KM:g} km), obstacles '
                    '(white) over the goal PDF')
    return _save(figure, out / 'fig5_positions.png')


def _trajectories(axis: Any, run: RunData, title: str) -> None:
    """Each AUV's path over the time-averaged goal PDF, start (circle) and end (triangle)."""
    image = _pdf_image(axis, run.snapshot_at(float(run.times_s[-1])), run.scenario)
    image.set_alpha(0.6)
    _roi_axes(axis, run.scenario, run.obstacles_m)
    colors = plt.get_cmap('tab20')(np.linspace(0.0, 1.0, run.positions_m.shape[1]))
    for auv, color in enumerate(colors):
        path = run.positions_m[:, auv] / KM
        axis.plot(path[:, 0], path[:, 1], color=color, linewidth=1.2, zorder=4)
        axis.plot(*path[0], 'o', color=color, markersize=4, zorder=5)
        axis.plot(*path[-1], '^', color=color, markeredgecolor='black', markersize=6, zorder=5)
    axis.set_title(title, fontsize=10)


def figure_trajectories(runs: list[RunData], out: Path, name: str) -> Path:
    """Fig. 6 (the w_f = 0 run) and, beside it, the runs it is compared with."""
    figure, axes = plt.subplots(1, len(runs), figsize=(6.2 * len(runs), 5.6), squeeze=False)
    for axis, run in zip(axes[0], runs):
        planner = run.scenario.settings.planner
        _trajectories(axis, run, f'{run.name}: mode {planner.mode}, w_f = '
                      f'{planner.attraction_weight:g}, w_E = {planner.energy_weight:g}'
                      f'\n(start o, end ▲; background f* at the end)')
    return _save(figure, out / name)


def figure_energy(runs: list[RunData], out: Path) -> Path:
    """Fig. 7: fleet energy (eq. 3, R = I) over time for a sweep of w_E with w_f = 1."""
    ordered = sorted(runs, key=lambda run: run.scenario.settings.planner.energy_weight)
    figure, (left, right) = plt.subplots(1, 2, figsize=(12, 4.8))
    weights, totals = [], []
    for run in ordered:
        weight = run.scenario.settings.planner.energy_weight
        total = (run.energy - run.energy[0]).sum(axis=1) / 1e6
        left.plot(run.times_s / 3600.0, total, label=f'w_E = {weight:g}')
        weights.append(weight)
        totals.append(total[-1])
    left.set_xlabel('time [h]')
    left.set_ylabel('energy, all AUVs: ∫ Σ|ẋ - v|² dt [km²/s]')
    left.legend()
    left.grid(alpha=0.3)
    right.bar([f'{weight:g}' for weight in weights], totals, color='tab:blue')
    right.set_xlabel('w_E (w_f = 1)')
    right.set_ylabel('energy at the end [km²/s]')
    for position, value in enumerate(totals):
        right.text(position, value, f'{value:.3f}', ha='center', va='bottom', fontsize=9)
    figure.suptitle('Energy for a sweep of w_E (eq. 3 with R = I, so runs are comparable)')
    return _save(figure, out / 'fig7_energy.png')


def figure_detection(metrics: list[dict[str, Any]], out: Path, *,
                     track_duration_s: float) -> Path:
    """Track-detection probability over track start time, each run with its standard error;
    runs shorter than a track (track_duration_s, Delta T) have none, which the figure says."""
    figure, axis = plt.subplots(figsize=(8.5, 5.0))
    if not any(row['series']['track_start_s'] for row in metrics):
        axis.text(0.5, 0.5, f'No track fits in these runs: a track lasts ΔT = '
                  f'{track_duration_s / 3600.0:g} h\n(track_detection.track_duration_s), '
                  'longer than the runs.', transform=axis.transAxes, ha='center', va='center')
    for row in metrics:
        series = row['series']
        if not series['track_start_s']:
            continue
        starts = np.asarray(series['track_start_s']) / 3600.0
        values = np.asarray(series['track_detection'])
        errors = np.asarray(series['track_detection_stderr'])
        line, = axis.plot(starts, values, marker='o', markersize=3,
                          label=f'{row["run"]} (mean {row["track_detection_mean"]:.3f})')
        axis.fill_between(starts, values - errors, values + errors, color=line.get_color(),
                          alpha=0.2)
    axis.set_xlabel('track start time [h] (each track lasts ΔT)')
    axis.set_ylabel('P(track detected by ≥ k sensors)')
    axis.set_ylim(bottom=0.0)
    axis.grid(alpha=0.3)
    if axis.lines:
        axis.legend(fontsize=8)
    axis.set_title('Cooperative track detection by the recorded network (Monte Carlo)')
    return _save(figure, out / 'fig_track_detection.png')


def figure_following(metrics: list[dict[str, Any]], out: Path) -> Path:
    """Does the fleet follow f*? Its f* mass in the FOVs and energy distance to f* over time
    (solid), beside the level of as many sensors sampled from f* (dashed, once per goal PDF:
    runs on the same f* share it)."""
    figure, (left, right) = plt.subplots(1, 2, figsize=(13, 5.2))
    colors = plt.get_cmap('tab20')(np.linspace(0.0, 1.0, max(len(metrics), 2)))
    sampled_drawn: set[float] = set()
    for row, color in zip(metrics, colors):
        series = row['series']
        hours = np.asarray(series['sample_s']) / 3600.0
        left.plot(hours, series['fov_mass'], color=color, label=row['run'])
        right.plot(hours, np.asarray(series['energy_distance_m']) / KM, color=color)
        key = round(float(np.nanmean(series['sampled_energy_distance_m'])), -2)
        if key not in sampled_drawn:
            sampled_drawn.add(key)
            style = dict(linestyle='--', color='black', linewidth=0.9,
                         label='n samples of f*' if len(sampled_drawn) == 1 else None)
            left.plot(hours, series['sampled_fov_mass'], **style)
            right.plot(hours, np.asarray(series['sampled_energy_distance_m']) / KM, **style)
    left.set_ylabel('f* mass inside the union of the FOVs')
    left.set_ylim(0.0, 1.0)
    right.set_ylabel('energy distance from the fleet to f* [km]')
    right.set_yscale('log')
    for axis in (left, right):
        axis.set_xlabel('time [h]')
        axis.grid(alpha=0.3)
    left.legend(fontsize=7, ncol=2)
    figure.suptitle('Following the goal PDF: each run (solid) beside n sensors sampled from its '
                    f'f* (dashed, {SAMPLED_FLEETS} draws)')
    return _save(figure, out / 'fig_following.png')


def _save(figure: Any, path: Path) -> Path:
    """Write a PNG and close the figure."""
    figure.savefig(path, dpi=110, bbox_inches='tight')
    plt.close(figure)
    return path


def report(directory: Path, *, tracks_per_time: int, seed: int | None) -> Path:
    """Write metrics, figures and report.md for a run or a comparison directory."""
    if (directory / 'summary.json').is_file():
        paths = [directory]
    else:
        paths = sorted(path.parent for path in directory.glob('*/summary.json'))
    if not paths:
        raise ScenarioError(f'{directory}: no summary.json in it or in its subdirectories')
    runs = {path.name: load_run(path) for path in paths}
    out = directory / 'report'
    out.mkdir(exist_ok=True)
    metrics = []
    baselines: dict[str, dict[str, Any]] = {}
    began = time.monotonic()
    for index, run in enumerate(runs.values(), start=1):
        print(f'[report] metrics {index}/{len(runs)}: {run.name} '
              f'({time.monotonic() - began:.0f} s)', flush=True)
        row = run_metrics(run, tracks_per_time=tracks_per_time,
                          seed=run.scenario.seed if seed is None else seed, baselines=baselines)
        write_json_atomically(run.path / 'metrics.json', row)
        metrics.append(row)
    print(f'[report] the table and figures ({time.monotonic() - began:.0f} s)', flush=True)
    table = write_table(metrics, out)
    main_run = runs.get('pdf', next(iter(runs.values())))
    current_figure, fit_errors = figure_current(main_run, out)
    figures = [('Fig. 3: ocean current', current_figure),
               (f'Fig. 4: goal PDF at t = {figure_pdf_time_s(main_run) / 3600.0:.2f} h',
                figure_pdf(main_run, out)),
               ('Fig. 5: AUV positions over the PDF', figure_positions(main_run, out))]
    pairs = [('wf0', 'pdf', ''), ('wf0_equal_weights', 'pdf_equal_weights', ', equal weights')]
    pairs = [(runs[without], runs[with_pdf], label) for without, with_pdf, label in pairs
             if without in runs and with_pdf in runs]
    for without, with_pdf, label in pairs:
        figures.append((f'Fig. 6: trajectories with w_f = 0 (left) and w_f = 1 (right){label}',
                        figure_trajectories([without, with_pdf], out,
                                            f'fig6_trajectories_{without.name}.png')))
    if not pairs:
        figures.append(('Trajectories', figure_trajectories([main_run], out,
                                                            'fig_trajectories.png')))
    attraction = main_run.scenario.settings.planner.attraction
    sweep = [run for run in runs.values()
             if run.scenario.settings.planner.mode == 'pdf'
             and run.scenario.settings.planner.attraction == attraction
             and run.scenario.settings.planner.attraction_weight == 1.0
             and run.scenario.settings.optimizer.enabled]
    if len(sweep) > 1:
        figures.append(('Fig. 7: energy for a sweep of w_E', figure_energy(sweep, out)))
    drawn: set[str] = set()
    plotted = []
    for row in metrics:
        match = DRAW_SUFFIX.match(row['run'])
        if match is None or match['group'] not in drawn:
            plotted.append(row)
            drawn |= set() if match is None else {match['group']}
    figures.append(('Track-detection probability over time (of a group of draws, its first)',
                    figure_detection(plotted, out, track_duration_s=parse_track_detection(
                        main_run.scenario)[0].duration_s)))
    figures.append(('Following the goal PDF: f* mass in the FOVs and energy distance to f*',
                    figure_following(plotted, out)))
    lines = [f'# Mission report: {directory.name}', '',
             f'Runs: {", ".join(runs)}; {metrics[0]["simulated_h"]:.2f} simulated hours each; '
             f'{tracks_per_time} Monte Carlo tracks per start time.', '', table, '']
    data_source = main_run.summary.get('current_data_source') or {}
    if data_source.get('description'):
        lines += [f'Current data ({main_run.name}): {data_source["description"]}.', '']
    if fit_errors:
        lines += [f'The eq.-20 network against the HF-radar data ({main_run.name}), RMS error '
                  'over the measured cells of W:', '', '| data time [h] | RMS [m/s] | cells |',
                  '|---|---|---|']
        lines += [f'| {time_s / 3600.0:.2f} | {rms:.3f} | {cells} |'
                  for time_s, rms, cells in fit_errors]
        lines.append('')
    for caption, path in figures:
        lines += [f'## {caption}', '', f'![{caption}]({path.name})', '']
    report_path = out / 'report.md'
    report_path.write_text('\n'.join(lines), encoding='utf-8')
    return report_path


def main(argv: list[str] | None = None) -> int:
    """Entry point of scripts/report.sh."""
    parser = argparse.ArgumentParser(
        prog='report.sh', description='Metrics, table and figures of a mission directory '
        '(scripts/run_mission.sh --out) or of a comparison directory (scripts/compare.sh).')
    parser.add_argument('directory', type=Path)
    parser.add_argument('--tracks-per-time', type=int, default=2000,
                        help='Monte Carlo target tracks per start time (default 2000)')
    parser.add_argument('--seed', type=int, default=None,
                        help='seed of the tracks (default: the scenario seed)')
    arguments = parser.parse_args(argv)
    if arguments.tracks_per_time < 1:
        parser.error('--tracks-per-time: must be >= 1')
    try:
        path = report(arguments.directory, tracks_per_time=arguments.tracks_per_time,
                      seed=arguments.seed)
    except (ScenarioError, ValueError, OSError) as error:
        print(f'[report] ERROR: {error}', file=sys.stderr)
        return 2
    print(f'[report] {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
