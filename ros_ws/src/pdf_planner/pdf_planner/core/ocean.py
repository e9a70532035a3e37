"""Ground-truth ocean currents felt by the simulated AUVs: synthetic shelf flow or HF radar."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Protocol, Sequence

import numpy as np

from pdf_planner.core.geodesy import GeoFrame
from pdf_planner.core.scenario import Roi, Scenario, ScenarioError, as_float, as_int, require

M2_PERIOD_S = 12.4206012 * 3600.0   # principal lunar semi-diurnal tide


class OceanField(Protocol):
    """Anything that gives the current velocity v(x, y, t) in the local ROI frame."""

    def velocity(self, points: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """Current [m/s] (N, 2) at points (N, 2) [m] and times t [s] (scalar or (N,))."""

    def describe(self) -> str:
        """One line naming the data source (goes into the model's metadata)."""

    def data_source(self) -> dict[str, Any]:
        """The data source as JSON-ready fields (summary.json's current_data_source)."""


def points_and_times(points: np.ndarray, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate the velocity() arguments: (N, 2) points and a scalar or (N,) time array."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f'points: expected shape (N, 2), got {points.shape}')
    times = np.asarray(t, dtype=float)
    if times.ndim not in (0, 1) or (times.ndim == 1 and len(times) != len(points)):
        raise ValueError(f't: expected a scalar or shape ({len(points)},), got {times.shape}')
    return points, times


@dataclass(frozen=True)
class ShelfFlowParams:
    """Parameters of the synthetic shelf flow (scenario `current.synthetic`)."""

    mean_speed_mps: float = 0.27       # along-shelf current at the ROI centre
    mean_heading_deg: float = 215.0    # direction it flows toward, clockwise from north
    mean_shear_fraction: float = 0.15  # along-shelf speed grows offshore by up to this fraction
    tide_major_mps: float = 0.08       # M2 tidal-ellipse semi-major axis
    tide_minor_mps: float = 0.03       # semi-minor axis (counter-clockwise rotation if > 0)
    tide_heading_deg: float = 125.0    # direction of the major axis, clockwise from north
    tide_period_s: float = M2_PERIOD_S
    eddy_count: int = 3
    eddy_speed_mps: float = 0.06       # peak swirl speed of the largest eddy
    eddy_radius_m: float = 18000.0     # radius of peak swirl
    eddy_drift_mps: float = 0.05       # eddies drift down-shelf at this speed

    @classmethod
    def from_section(cls, section: Mapping[str, Any]) -> ShelfFlowParams:
        """Validate the scenario's `current.synthetic` mapping; missing keys keep the defaults."""
        where = 'current.synthetic'
        if not isinstance(section, Mapping):
            raise ScenarioError(f'{where}: expected a mapping, got {type(section).__name__}')
        known = cls.__dataclass_fields__
        unknown = sorted(set(section) - set(known))
        if unknown:
            raise ScenarioError(f'{where}.{unknown[0]}: unknown field')
        values: dict[str, Any] = {}
        for key, value in section.items():
            field = f'{where}.{key}'
            if key == 'eddy_count':
                values[key] = as_int(value, field, minimum=0)
            elif key in ('tide_period_s', 'eddy_radius_m'):
                values[key] = as_float(value, field, strictly_positive=True)
            elif key.endswith('_deg') or key in ('mean_shear_fraction', 'tide_minor_mps'):
                values[key] = as_float(value, field)
            else:
                values[key] = as_float(value, field, minimum=0.0)
        return cls(**values)


def _unit_toward(heading_deg: float) -> np.ndarray:
    """Unit vector (east, north) of a direction given clockwise from north."""
    heading = math.radians(heading_deg)
    return np.array([math.sin(heading), math.cos(heading)])


class SyntheticShelfOcean:
    """A plausible shelf flow: along-shelf mean current + M2 tidal ellipse + drifting eddies.

    The mean current flows toward mean_heading_deg and strengthens offshore (to its left when
    facing down-shelf on the US East Coast) with a tanh profile, the tide is spatially uniform,
    and each eddy is a Gaussian vortex u_theta(r) = V (r / R) exp((1 - r^2 / R^2) / 2), peaking
    at V for r = R. The three parts are divergence-free. Eddy centres, senses, sizes and the
    tidal phase are drawn from the seed, so the field is deterministic.
    """

    def __init__(self, *, length_x_m: float, length_y_m: float, seed: int,
                 params: ShelfFlowParams | None = None) -> None:
        self.params = params or ShelfFlowParams()
        self.seed = int(seed)
        p = self.params
        rng = np.random.default_rng(self.seed)
        self._centre = np.array([0.5 * length_x_m, 0.5 * length_y_m])
        self._along = _unit_toward(p.mean_heading_deg)
        self._cross = np.array([-self._along[1], self._along[0]])  # offshore, left of along
        half_width_m = 0.5 * (abs(self._cross[0]) * length_x_m + abs(self._cross[1]) * length_y_m)
        self._inv_half_width = 1.0 / half_width_m
        self._omega = 2.0 * math.pi / p.tide_period_s
        self._tide_phase = float(rng.uniform(0.0, 2.0 * math.pi))
        major = _unit_toward(p.tide_heading_deg)
        self._tide_major = p.tide_major_mps * major
        self._tide_minor = p.tide_minor_mps * np.array([-major[1], major[0]])
        self._eddy_start, radii = self._place_eddies(rng, length_x_m, length_y_m)
        senses = rng.choice([-1.0, 1.0], size=p.eddy_count)
        speeds = p.eddy_speed_mps * rng.uniform(0.7, 1.0, size=p.eddy_count)
        self._eddy_gain = senses * speeds / radii   # u = gain * (-dy, dx) * exp(0.5 - r^2 / R^2)
        self._eddy_half_inv_r2 = 0.5 / radii ** 2
        self._eddy_drift = p.eddy_drift_mps * self._along

    def _place_eddies(self, rng: np.random.Generator, length_x_m: float,
                      length_y_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Eddy centres in W, 2.5 nominal radii apart when they fit, and their radii."""
        p = self.params
        radii = p.eddy_radius_m * rng.uniform(0.8, 1.2, size=p.eddy_count)
        low = np.minimum([0.5 * p.eddy_radius_m] * 2, [0.5 * length_x_m, 0.5 * length_y_m])
        high = np.array([length_x_m, length_y_m]) - low
        centres: list[np.ndarray] = []
        for _ in range(1000):
            if len(centres) == p.eddy_count:
                break
            candidate = rng.uniform(low, high)
            if all(np.hypot(*(candidate - c)) >= 2.5 * p.eddy_radius_m for c in centres):
                centres.append(candidate)
        while len(centres) < p.eddy_count:
            centres.append(rng.uniform(low, high))
        return np.array(centres).reshape(p.eddy_count, 2), radii

    def describe(self) -> str:
        """Data-source line for model metadata."""
        return f'synthetic shelf flow, seed {self.seed}, {self.params}'

    def data_source(self) -> dict[str, Any]:
        """The data source for summary.json."""
        return {'source': 'synthetic', 'description': self.describe()}

    def velocity(self, points: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """Current [m/s] (N, 2) at points (N, 2) [m] at times t [s], scalar or (N,)."""
        points, times = points_and_times(points, t)
        p = self.params
        offshore = (points - self._centre) @ self._cross
        speed = p.mean_speed_mps * (
            1.0 + p.mean_shear_fraction * np.tanh(offshore * self._inv_half_width))
        result = speed[:, None] * self._along
        phase = self._omega * times - self._tide_phase
        if times.ndim == 0:
            result += math.cos(phase) * self._tide_major + math.sin(phase) * self._tide_minor
            centres = self._eddy_start + float(times) * self._eddy_drift
        else:
            result += (np.cos(phase)[:, None] * self._tide_major
                       + np.sin(phase)[:, None] * self._tide_minor)
            centres = self._eddy_start + times[:, None, None] * self._eddy_drift
        offset = points[:, None, :] - centres                          # (N, K, 2)
        weight = self._eddy_gain * np.exp(
            0.5 - (offset * offset).sum(axis=2) * self._eddy_half_inv_r2)
        swirl = np.einsum('nk,nki->ni', weight, offset)
        result[:, 0] -= swirl[:, 1]
        result[:, 1] += swirl[:, 0]
        return result


class GriddedOcean:
    """Currents on a regular x-y grid at increasing times, trilinearly interpolated.

    Queries outside the grid or its time span take the nearest edge value. valid marks the
    measured cells (the rest filled or unknown), to score a model on the data alone.
    """

    def __init__(self, *, x_m: np.ndarray, y_m: np.ndarray, t_s: np.ndarray, u_mps: np.ndarray,
                 v_mps: np.ndarray, source: str, valid: np.ndarray | None = None,
                 summary: Mapping[str, Any] | None = None) -> None:
        self.x_m, self.y_m, self.t_s = (np.asarray(a, dtype=float) for a in (x_m, y_m, t_s))
        for name, axis in (('x_m', self.x_m), ('y_m', self.y_m)):
            step = (axis[-1] - axis[0]) / max(len(axis) - 1, 1) if axis.ndim == 1 else 0.0
            if len(axis) < 2 or step <= 0.0 or np.abs(np.diff(axis) - step).max() > 1e-3 * step:
                raise ValueError(f'{name}: expected an increasing uniform axis of >= 2 values')
        if self.t_s.ndim != 1 or len(self.t_s) < 1 or np.any(np.diff(self.t_s) <= 0.0):
            raise ValueError('t_s: expected strictly increasing times')
        shape = (len(self.t_s), len(self.y_m), len(self.x_m))
        self._uv = np.stack([np.asarray(u_mps, dtype=float), np.asarray(v_mps, dtype=float)],
                            axis=-1)
        if self._uv.shape != shape + (2,) or not np.all(np.isfinite(self._uv)):
            raise ValueError(f'u_mps, v_mps: expected finite arrays of shape {shape}')
        self.valid = (np.ones(shape, dtype=bool) if valid is None
                      else np.asarray(valid, dtype=bool))
        if self.valid.shape != shape:
            raise ValueError(f'valid: expected shape {shape}, got {self.valid.shape}')
        self._source = source
        self._summary = dict(summary or {'source': 'gridded'})
        self._dx = (self.x_m[-1] - self.x_m[0]) / (len(self.x_m) - 1)
        self._dy = (self.y_m[-1] - self.y_m[0]) / (len(self.y_m) - 1)

    @property
    def time_span_s(self) -> tuple[float, float]:
        """First and last data time [s]."""
        return float(self.t_s[0]), float(self.t_s[-1])

    def describe(self) -> str:
        """Data-source line for model metadata."""
        return self._source

    def data_source(self) -> dict[str, Any]:
        """The data source for summary.json: for HF radar its files, times and the valid,
        filled and unknown shares of W."""
        return {**self._summary, 'description': self._source}

    def fit_error_by_time(self, predict: Callable[[np.ndarray, float], np.ndarray],
                          roi: Roi) -> list[tuple[float, float, int]]:
        """(time [s], RMS vector error [m/s], cells) of a model predict(points, t) against the
        measured cells over W at each data time; filled and unknown cells do not count."""
        xs, ys = np.meshgrid(self.x_m, self.y_m)
        over_w = roi.contains(np.stack([xs, ys], axis=-1))
        errors = []
        for index, time_s in enumerate(self.t_s.tolist()):
            cells = over_w & self.valid[index]
            if not cells.any():
                continue
            points = np.column_stack([xs[cells], ys[cells]])
            difference = predict(points, time_s) - self._uv[index][cells]
            errors.append((time_s, float(np.sqrt(np.mean(np.sum(difference ** 2, axis=1)))),
                           int(cells.sum())))
        return errors

    def velocity(self, points: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """Current [m/s] (N, 2) at points (N, 2) [m] at times t [s], scalar or (N,)."""
        points, times = points_and_times(points, t)
        times = np.broadcast_to(times, (len(points),))
        ix, fx = self._cell(points[:, 0], self.x_m[0], self._dx, len(self.x_m))
        iy, fy = self._cell(points[:, 1], self.y_m[0], self._dy, len(self.y_m))
        if len(self.t_s) == 1:
            it = np.zeros(len(points), dtype=int)
            ft = np.zeros(len(points))
            it_next = it
        else:
            clipped = np.clip(times, self.t_s[0], self.t_s[-1])
            it = np.clip(np.searchsorted(self.t_s, clipped, side='right') - 1, 0,
                         len(self.t_s) - 2)
            ft = (clipped - self.t_s[it]) / (self.t_s[it + 1] - self.t_s[it])
            it_next = it + 1
        result = np.zeros((len(points), 2))
        for layer, weight_t in ((it, 1.0 - ft), (it_next, ft)):
            for row, weight_y in ((iy, 1.0 - fy), (iy + 1, fy)):
                for col, weight_x in ((ix, 1.0 - fx), (ix + 1, fx)):
                    result += (weight_t * weight_y * weight_x)[:, None] * self._uv[layer, row, col]
        return result

    @staticmethod
    def _cell(coord: np.ndarray, origin: float, step: float,
              count: int) -> tuple[np.ndarray, np.ndarray]:
        """Lower cell index and fraction along one uniform axis, clamped to the grid."""
        position = np.clip((coord - origin) / step, 0.0, count - 1.0)
        index = np.minimum(position.astype(int), count - 2)
        return index, position - index


def ocean_from_scenario(scenario: Scenario) -> OceanField:
    """The ground-truth ocean named by the scenario's `current` section.

    HF radar is read by core.hfradar, which builds on this module's GriddedOcean: it is
    imported here, where it is asked for.
    """
    section = scenario.section('current')
    source = require(section, 'source', 'current')
    if source == 'synthetic':
        return SyntheticShelfOcean(
            length_x_m=scenario.roi.length_x_m, length_y_m=scenario.roi.length_y_m,
            seed=scenario.seed,
            params=ShelfFlowParams.from_section(section.get('synthetic') or {}))
    if source != 'hfradar':
        raise ScenarioError(f'current.source: expected synthetic or hfradar, got {source!r}')
    from pdf_planner.core import hfradar as radar
    settings = require(section, 'hfradar', 'current')
    path = require(settings, 'path', 'current.hfradar')

    def bound(key: str, default: float | None, **limits: Any) -> float | None:
        value = settings.get(key, default)
        return None if value is None else as_float(value, f'current.hfradar.{key}', **limits)

    try:
        return radar.load_hfradar(
            path, frame=GeoFrame.from_roi(scenario.section('roi'), scenario.roi),
            roi=scenario.roi, gdop_max=bound('gdop_max', None, strictly_positive=True),
            max_uncertainty=bound('max_uncertainty', radar.MAX_UNCERTAINTY,
                                  strictly_positive=True),
            start_time=scenario.time.start_utc,
            max_fill_m=bound('max_fill_m', radar.MAX_FILL_M, strictly_positive=True),
            min_known_fraction=bound('min_known_fraction', radar.MIN_KNOWN_FRACTION,
                                     minimum=0.0, maximum=1.0),
            mission_s=(scenario.time.start_s, scenario.time.end_s),
            max_time_gap_s=bound('max_time_gap_s', radar.MAX_TIME_GAP_S,
                                 strictly_positive=True),
            base_dir=None if scenario.source_path is None else scenario.source_path.parent)
    except ValueError as error:
        if isinstance(error, ScenarioError):
            raise
        raise ScenarioError(f'current.hfradar.path: {error}') from None


def advect(field: OceanField, points_m: np.ndarray, times_s: np.ndarray) -> np.ndarray:
    """Where the current carries points released at times_s[0]: the Lagrangian trajectories
    dx/dt = v(x, t) by the classical fourth-order Runge-Kutta method, one step between each
    pair of consecutive times.

    Args:
        field: the current.
        points_m: (m, 2) positions at times_s[0] [m].
        times_s: (K,) increasing times [s], K >= 1.

    Returns:
        (K, m, 2) positions at times_s [m].
    """
    points = np.asarray(points_m, dtype=float).reshape(-1, 2)
    times = np.asarray(times_s, dtype=float)
    if times.ndim != 1 or not len(times) or np.any(np.diff(times) <= 0.0):
        raise ValueError('times_s: expected at least one time, strictly increasing')
    path = np.empty((len(times), len(points), 2))
    path[0] = points
    for index in range(1, len(times)):
        start_s, step_s = times[index - 1], times[index] - times[index - 1]
        here = path[index - 1]
        k1 = field.velocity(here, start_s)
        k2 = field.velocity(here + 0.5 * step_s * k1, start_s + 0.5 * step_s)
        k3 = field.velocity(here + 0.5 * step_s * k2, start_s + 0.5 * step_s)
        k4 = field.velocity(here + step_s * k3, start_s + step_s)
        path[index] = here + step_s / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return path


def sample_grid(field: OceanField, *, length_x_m: float, length_y_m: float,
                grid: Sequence[int], times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sample a field on a grid x times (a forecast): inputs (N, 3) [x, y, t], targets (N, 2)."""
    nx, ny = (int(n) for n in grid)
    if nx < 2 or ny < 2:
        raise ValueError(f'grid: expected at least 2 x 2 points, got {grid}')
    xs, ys = np.meshgrid(np.linspace(0.0, length_x_m, nx), np.linspace(0.0, length_y_m, ny))
    plane = np.column_stack([xs.ravel(), ys.ravel()])
    inputs, targets = [], []
    for time_s in np.asarray(times_s, dtype=float):
        inputs.append(np.column_stack([plane, np.full(len(plane), time_s)]))
        targets.append(field.velocity(plane, time_s))
    return np.concatenate(inputs), np.concatenate(targets)
