"""What a recorded mission achieved: track detection by the real network, coverage, safety."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from pdf_planner.core.detection.coverage import TrackModel
from pdf_planner.core.geometry.polygons import polygon_distances, segment_distances
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.scenario import Roi


@dataclass(frozen=True)
class TrackSet:
    """Target tracks of eq. 5: start point, constant velocity, start time, common duration."""

    starts_m: np.ndarray          # (N, 2) x_T0 [m]
    velocities_mps: np.ndarray    # (N, 2) V (cos theta, sin theta) [m/s]
    start_times_s: np.ndarray     # (N,) time the target enters at x_T0 [s]
    duration_s: float             # Delta T [s]


def sample_tracks(track: TrackModel, *, roi: Roi, start_times_s: Sequence[float],
                  tracks_per_time: int, rng: np.random.Generator) -> TrackSet:
    """tracks_per_time tracks for each start time: x_T0 ~ f_T (uniform on W), theta, V as track.

    The same f_T, f_V and f_theta the optimizer integrates (eqs. 5-8); drawing from one seed
    gives every compared run the same tracks (common random numbers).
    """
    if tracks_per_time < 1:
        raise ValueError(f'tracks_per_time: must be >= 1, got {tracks_per_time}')
    times = np.repeat(np.asarray(start_times_s, dtype=float), tracks_per_time)
    starts = rng.uniform(0.0, 1.0, (len(times), 2)) * [roi.length_x_m, roi.length_y_m]
    headings, speeds = track.sample(len(times), rng)
    velocities = speeds[:, None] * np.stack([np.cos(headings), np.sin(headings)], axis=-1)
    return TrackSet(starts_m=starts, velocities_mps=velocities, start_times_s=times,
                    duration_s=track.duration_s)


def _interpolate(times_s: np.ndarray, values: np.ndarray, query_s: np.ndarray) -> np.ndarray:
    """Piecewise-linear values (K, ...) at query times (...) -> (query..., value...)."""
    index = np.clip(np.searchsorted(times_s, query_s, side='right') - 1, 0, len(times_s) - 2)
    span = times_s[index + 1] - times_s[index]
    fraction = np.clip((query_s - times_s[index]) / np.where(span > 0, span, 1.0), 0.0, 1.0)
    fraction = fraction.reshape(fraction.shape + (1,) * (values.ndim - 1))
    return values[index] * (1.0 - fraction) + values[index + 1] * fraction


def detection_counts(tracks: TrackSet, *, times_s: np.ndarray, positions_m: np.ndarray,
                     radius_m: float, active: np.ndarray | None = None,
                     resolution_s: float = 60.0, batch: int = 512) -> np.ndarray:
    """Number of distinct sensors that detect each track (CPA within r, paper Sec. II-III).

    Sensor j detects track i when, at some time t in [t_i, t_i + Delta T], the target x_T(t) of
    eq. 5 is within r of sensor j's recorded position x_j(t) at the same time t (not of any
    position the sensor takes at another time). Both are taken linear in time between instants
    resolution_s apart (the sensors interpolated from the record), so the closest approach on
    each interval is exact for that motion. A sensor counts only while it is active.

    Args:
        tracks: the target tracks; every track must lie within the recorded times.
        times_s: (K,) increasing recorded times [s], K >= 2.
        positions_m: (K, n, 2) sensor positions at times_s [m].
        radius_m: FOV radius r [m].
        active: (K, n) bool, False once a sensor is out (collided); all active if None.
        resolution_s: time between the closest-approach instants [s].
        batch: tracks evaluated at once (memory).

    Returns:
        (N,) int detections by distinct sensors.
    """
    times_s = np.asarray(times_s, dtype=float)
    positions = np.asarray(positions_m, dtype=float)
    if times_s.ndim != 1 or len(times_s) < 2 or np.any(np.diff(times_s) <= 0.0):
        raise ValueError('times_s: need at least 2 strictly increasing times')
    if positions.shape[:1] != times_s.shape or positions.ndim != 3 or positions.shape[2] != 2:
        raise ValueError(f'positions_m: expected shape ({len(times_s)}, n, 2), '
                         f'got {positions.shape}')
    if not radius_m > 0.0 or not resolution_s > 0.0:
        raise ValueError('radius_m and resolution_s: must be > 0')
    starts, ends = tracks.start_times_s, tracks.start_times_s + tracks.duration_s
    if len(starts) and (starts.min() < times_s[0] - 1e-9 or ends.max() > times_s[-1] + 1e-9):
        raise ValueError(f'tracks: start and end times must lie in the record '
                         f'[{times_s[0]:g}, {times_s[-1]:g}] s')
    alive = (np.ones(positions.shape[:2], dtype=bool) if active is None
             else np.asarray(active, dtype=bool))
    segments = max(1, math.ceil(tracks.duration_s / resolution_s))
    offsets_s = np.linspace(0.0, tracks.duration_s, segments + 1)
    counts = np.zeros(len(starts), dtype=int)
    for first in range(0, len(starts), batch):
        rows = slice(first, first + batch)
        query_s = starts[rows, None] + offsets_s                      # (B, Q+1)
        sensors = _interpolate(times_s, positions, query_s)           # (B, Q+1, n, 2)
        index = np.clip(np.searchsorted(times_s, query_s, side='right') - 1, 0, None)
        up = alive[index]                                             # (B, Q+1, n)
        targets = (tracks.starts_m[rows, None, :]
                   + offsets_s[None, :, None] * tracks.velocities_mps[rows, None, :])
        relative = targets[:, :, None, :] - sensors                  # (B, Q+1, n, 2)
        distances = segment_distances(np.zeros(2), relative[:, :-1], relative[:, 1:])
        seen = (distances <= radius_m) & up[:, :-1] & up[:, 1:]
        counts[rows] = np.count_nonzero(seen.any(axis=1), axis=1)
    return counts


def detection_probability_by_time(counts: np.ndarray, start_times_s: np.ndarray, *,
                                  required: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fraction of tracks detected by >= k sensors for each start time.

    Returns:
        unique start times (S,) [s], probabilities (S,), standard errors (S,).
    """
    times, inverse = np.unique(np.asarray(start_times_s, dtype=float), return_inverse=True)
    detected = (np.asarray(counts) >= required).astype(float)
    totals = np.bincount(inverse, minlength=len(times)).astype(float)
    probabilities = np.bincount(inverse, weights=detected, minlength=len(times)) / totals
    errors = np.sqrt(np.maximum(probabilities * (1.0 - probabilities), 0.0) / totals)
    return times, probabilities, errors


def union_mass(density: np.ndarray, points_m: np.ndarray, cell_area_m2: float,
               positions_m: np.ndarray, radius_m: float) -> float:
    """Goal-PDF mass inside the union of the FOV disks: sum of f* dA over covered cells.

    Args:
        density: (...,) f* at the cell centres points_m (..., 2) [1/m^2].
        cell_area_m2: area of one cell [m^2].
        positions_m: (n, 2) sensor positions [m].
        radius_m: FOV radius r [m].
    """
    points = np.asarray(points_m, dtype=float).reshape(-1, 2)
    sensors = np.asarray(positions_m, dtype=float).reshape(-1, 2)
    squared = ((points[:, None, :] - sensors[None, :, :]) ** 2).sum(axis=-1)
    covered = (squared <= radius_m * radius_m).any(axis=1)
    return float(np.asarray(density, dtype=float).ravel()[covered].sum() * cell_area_m2)


def cell_probabilities(density: np.ndarray) -> np.ndarray:
    """A gridded density as the probability of each cell (normalized to sum to 1)."""
    mass = np.clip(np.asarray(density, dtype=float), 0.0, None)
    total = float(mass.sum())
    if not total > 0.0:
        raise ValueError('density: has no mass on the grid')
    return mass / total


def density_self_distance(density: np.ndarray, cell_m: tuple[float, float]) -> float:
    """E|Y - Y'| for Y, Y' independent draws of a density on a grid of cell centres [m].

    Y - Y' is distributed as the autocorrelation of the cell probabilities, computed by FFT on
    a grid padded to twice its size (no wrap-around): O(N log N) in the N cells, not N^2.

    Args:
        density: (ny, nx) density at the cell centres (any positive scale).
        cell_m: (dx, dy) cell size [m].
    """
    mass = cell_probabilities(density)
    rows, columns = mass.shape
    spectrum = np.fft.rfft2(mass, s=(2 * rows, 2 * columns))
    correlation = np.fft.irfft2(spectrum * np.conj(spectrum), s=(2 * rows, 2 * columns))
    lag_y = np.fft.fftfreq(2 * rows, d=1.0 / (2 * rows)) * cell_m[1]
    lag_x = np.fft.fftfreq(2 * columns, d=1.0 / (2 * columns)) * cell_m[0]
    return float(np.sum(np.clip(correlation, 0.0, None)
                        * np.hypot(lag_y[:, None], lag_x[None, :])))


def energy_distance(positions_m: np.ndarray, density: np.ndarray, points_m: np.ndarray, *,
                    self_distance_m: float) -> float:
    """Energy distance D^2 = 2 E|X - Y| - E|X - X'| - E|Y - Y'| from the fleet to f* [m].

    X is the empirical distribution of the n positions (a V-statistic: E|X - X'| averages all
    n^2 pairs, each point with itself included), Y is f* on the grid. D^2 >= 0 and is 0 only
    when the two agree; n independent samples of f* give E|Y - Y'| / n on average, the level
    of a random deployment of the fleet's size.

    Args:
        positions_m: (n, 2) sensor positions [m], n >= 1.
        density: f* at the cell centres points_m (..., 2).
        self_distance_m: E|Y - Y'| of the same grid (density_self_distance).
    """
    sensors = np.asarray(positions_m, dtype=float).reshape(-1, 2)
    if not len(sensors):
        raise ValueError('energy_distance: needs at least one position')
    points = np.asarray(points_m, dtype=float).reshape(-1, 2)
    mass = cell_probabilities(density).ravel()
    to_density = np.hypot(sensors[:, None, 0] - points[None, :, 0],
                          sensors[:, None, 1] - points[None, :, 1]) @ mass
    among = np.hypot(sensors[:, None, 0] - sensors[None, :, 0],
                     sensors[:, None, 1] - sensors[None, :, 1])
    return float(2.0 * to_density.mean() - among.mean() - self_distance_m)


class FollowingGrid:
    """f*(., t) on a grid of about cell_m cells over W, to measure how closely fixed or moving
    sensors follow it at t: the f* mass inside the union of their FOVs and their energy
    distance to f* (the paper's Fig. 5 claim: the sensors' density reflects the goal PDF)."""

    def __init__(self, mixture: GaussianMixture, *, cell_m: float) -> None:
        """The grid over mixture.roi and f* on it, with its E|Y - Y'|."""
        roi = mixture.roi
        nx = max(2, int(round(roi.length_x_m / cell_m)))
        ny = max(2, int(round(roi.length_y_m / cell_m)))
        xs, ys, self.density = mixture.grid(nx, ny)
        self.points = np.stack(np.meshgrid(xs, ys), axis=-1)
        self.cell_m = (roi.length_x_m / nx, roi.length_y_m / ny)
        self.self_distance_m = density_self_distance(self.density, self.cell_m)

    def fov_mass(self, positions_m: np.ndarray, radius_m: float) -> float:
        """f* mass inside the union of the FOV disks of radius_m at positions (n, 2) [m]."""
        return union_mass(self.density, self.points, self.cell_m[0] * self.cell_m[1],
                          positions_m, radius_m)

    def energy_distance(self, positions_m: np.ndarray) -> float:
        """Energy distance [m] from the n positions (n, 2) to f*."""
        return energy_distance(positions_m, self.density, self.points,
                               self_distance_m=self.self_distance_m)


@dataclass(frozen=True)
class FollowingSample:
    """How closely the fleet follows f* at one instant, beside n independent samples of f*."""

    fov_mass: float                     # f* mass inside the union of the FOVs
    energy_distance_m: float            # energy distance from the fleet to f* [m]
    sampled_fov_masses: np.ndarray      # (draws,) the same for each random fleet of n samples
    sampled_energy_distances_m: np.ndarray

    @property
    def sampled_fov_mass(self) -> float:
        """The sampled level: the random fleets' mean f* mass in the FOVs."""
        return float(self.sampled_fov_masses.mean())

    @property
    def sampled_energy_distance_m(self) -> float:
        """The random fleets' mean energy distance to f* [m]."""
        return float(self.sampled_energy_distances_m.mean())


def following(mixture: GaussianMixture, positions_m: np.ndarray, *, radius_m: float,
              cell_m: float, draws: int, rng: np.random.Generator) -> FollowingSample:
    """f* mass in the FOVs and energy distance to f* of the fleet and of `draws` random fleets
    of its size drawn from f* (FollowingGrid), the level of a random deployment of that size.

    Args:
        mixture: f*(., t).
        positions_m: (n, 2) the active sensors' positions [m], n >= 1.
        radius_m: FOV radius r [m].
        cell_m: grid cell size [m].
        draws: random fleets drawn for the sampled level.
        rng: their generator.
    """
    sensors = np.asarray(positions_m, dtype=float).reshape(-1, 2)
    grid = FollowingGrid(mixture, cell_m=cell_m)
    sampled = [mixture.sample(len(sensors), rng) for _ in range(draws)]
    return FollowingSample(
        fov_mass=grid.fov_mass(sensors, radius_m), energy_distance_m=grid.energy_distance(sensors),
        sampled_fov_masses=np.array([grid.fov_mass(fleet, radius_m) for fleet in sampled]),
        sampled_energy_distances_m=np.array([grid.energy_distance(fleet) for fleet in sampled]))


def static_detection(tracks: TrackSet, positions_m: np.ndarray, *, radius_m: float,
                     required: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """P(track detected by >= k sensors) by start time for sensors fixed at positions (n, 2).

    detection_counts of a record that holds the positions from the first track's start to the
    last one's end, each track one closest-approach interval: a target that moves linearly past
    a fixed point, exact.

    Returns:
        as detection_probability_by_time: start times (S,), probabilities (S,), errors (S,).
    """
    positions = np.asarray(positions_m, dtype=float).reshape(-1, 2)
    times = np.array([tracks.start_times_s.min(), tracks.start_times_s.max() + tracks.duration_s])
    counts = detection_counts(tracks, times_s=times, positions_m=np.stack([positions] * 2),
                              radius_m=radius_m, resolution_s=tracks.duration_s)
    return detection_probability_by_time(counts, tracks.start_times_s, required=required)


def mean_and_standard_error(values: Sequence[float]) -> tuple[float, float]:
    """Mean of independent draws and its standard error (sample standard deviation over the
    root of their number; 0 for a single draw)."""
    array = np.asarray(values, dtype=float)
    if not len(array):
        raise ValueError('mean_and_standard_error: no values')
    error = float(array.std(ddof=1) / math.sqrt(len(array))) if len(array) > 1 else 0.0
    return float(array.mean()), error


def _disk_lattice(radius_m: float, per_side: int) -> np.ndarray:
    """Points of a square lattice of per_side x per_side cells inside a disk at the origin."""
    centres = ((np.arange(per_side) + 0.5) / per_side * 2.0 - 1.0) * radius_m
    grid = np.stack(np.meshgrid(centres, centres), axis=-1).reshape(-1, 2)
    return grid[(grid ** 2).sum(axis=1) <= radius_m * radius_m]


def overlap_fraction(positions_m: np.ndarray, radius_m: float, *, per_side: int = 40) -> float:
    """1 - |union of FOVs| / sum |C_j|: 0 for disjoint FOVs, 1 - 1/n for n coincident ones.

    |union| = sum_j integral over C_j of 1 / c(x), with c(x) the number of disks covering x,
    evaluated on the same lattice in every disk (exact when no disks meet).
    """
    sensors = np.asarray(positions_m, dtype=float).reshape(-1, 2)
    if len(sensors) == 0:
        return 0.0
    lattice = _disk_lattice(radius_m, per_side)
    points = (sensors[:, None, :] + lattice[None, :, :]).reshape(-1, 2)
    squared = ((points[:, None, :] - sensors[None, :, :]) ** 2).sum(axis=-1)
    cover = np.count_nonzero(squared <= radius_m * radius_m * (1.0 + 1e-12), axis=1)
    return float(1.0 - np.mean(1.0 / np.maximum(cover, 1)))


def min_pairwise_distance(positions_m: np.ndarray) -> np.ndarray:
    """Smallest AUV-AUV distance at each time: positions (T, n, 2) -> (T,) [m] (inf if n < 2)."""
    positions = np.asarray(positions_m, dtype=float)
    if positions.shape[1] < 2:
        return np.full(len(positions), math.inf)
    offsets = positions[:, :, None, :] - positions[:, None, :, :]
    distances = np.sqrt((offsets ** 2).sum(axis=-1))
    distances[:, np.arange(positions.shape[1]), np.arange(positions.shape[1])] = math.inf
    return distances.min(axis=(1, 2))


@dataclass(frozen=True)
class TurnStatistics:
    """How hard a fleet turns over a record of consecutive steps."""

    mean_turn_rate_deg_s: float         # |heading change| / step time, over AUVs and steps
    per_auv_turn_rate_deg_s: np.ndarray  # (n,) the same per AUV
    fast_turn_fraction: float           # share of AUV-steps turning faster than fast_deg_s
    max_command_change_deg: float       # largest change of the commanded course in one step
    command_flip_fraction: float        # share of AUV-steps whose command changes by > 90 deg
    escaping_flip_fraction: float       # the share of those flips next to an escaping command


def turn_statistics(times_s: np.ndarray, headings_rad: np.ndarray, commands_rad: np.ndarray,
                    escaping: np.ndarray, active: np.ndarray, *,
                    fast_deg_s: float = 10.0) -> TurnStatistics:
    """Turn rates of the headings and the step-to-step changes of the commanded courses.

    Args:
        times_s: (K,) times of consecutive steps [s], strictly increasing, K >= 2.
        headings_rad: (K, n) body headings at those times [rad].
        commands_rad: (K, n) the course commanded at each of them [rad].
        escaping: (K, n) bool, the command came from the local-minimum escape (a flip counts
            as escaping when the command before or after it did).
        active: (K, n) bool; a step counts when the AUV is active at both ends.
        fast_deg_s: the turn rate above which a step is a fast turn [deg/s].
    """
    times_s = np.asarray(times_s, dtype=float)
    if times_s.ndim != 1 or len(times_s) < 2 or np.any(np.diff(times_s) <= 0.0):
        raise ValueError('times_s: need at least 2 strictly increasing times')
    headings = np.asarray(headings_rad, dtype=float)
    commands = np.asarray(commands_rad, dtype=float)
    if headings.ndim != 2 or headings.shape[0] != len(times_s) or \
            commands.shape != headings.shape:
        raise ValueError(f'headings_rad and commands_rad: expected shape ({len(times_s)}, n), '
                         f'got {headings.shape} and {commands.shape}')
    alive = np.asarray(active, dtype=bool)
    counted = alive[1:] & alive[:-1]
    if not counted.any():
        raise ValueError('active: no step with an active AUV')

    def change_deg(angles: np.ndarray) -> np.ndarray:
        return np.degrees(np.abs((np.diff(angles, axis=0) + math.pi) % (2.0 * math.pi)
                                 - math.pi))

    rates = change_deg(headings) / np.diff(times_s)[:, None]
    steps = change_deg(commands)
    flips = (steps > 90.0) & counted
    escapes = np.asarray(escaping, dtype=bool)
    per_auv = np.array([rates[counted[:, auv], auv].mean() if counted[:, auv].any()
                        else math.nan for auv in range(headings.shape[1])])
    return TurnStatistics(
        mean_turn_rate_deg_s=float(rates[counted].mean()), per_auv_turn_rate_deg_s=per_auv,
        fast_turn_fraction=float(np.mean(rates[counted] > fast_deg_s)),
        max_command_change_deg=float(steps[counted].max()),
        command_flip_fraction=float(np.mean(flips[counted])),
        escaping_flip_fraction=(float(np.mean((escapes[1:] | escapes[:-1])[flips]))
                                if flips.any() else 0.0))


def min_obstacle_distance(positions_m: np.ndarray, polygons_m: Sequence[np.ndarray]) -> np.ndarray:
    """Smallest AUV-obstacle signed distance at each time: (T, n, 2) -> (T,) [m]."""
    positions = np.asarray(positions_m, dtype=float)
    if not len(polygons_m):
        return np.full(len(positions), math.inf)
    distances = np.stack([polygon_distances(positions, polygon) for polygon in polygons_m])
    return distances.min(axis=(0, 2))
