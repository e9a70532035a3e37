"""The ocean current as the simulated AUVs feel it: what every field offers, and the gridded
field of measured currents (HF radar) trilinearly interpolated."""
from __future__ import annotations

from typing import Any, Callable, Mapping, Protocol, Sequence

import numpy as np

from pdf_planner.core.scenario import Roi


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

    def fit_error_by_time(self, predict: Callable[[np.ndarray, float], np.ndarray], roi: Roi,
                          span_s: tuple[float, float]) -> list[tuple[float, float, int]]:
        """(time [s], RMS vector error [m/s], cells) of a model predict(points, t) against the
        measured cells over W at each data time within span_s (the mission's, which the model
        was trained on); filled and unknown cells do not count."""
        xs, ys = np.meshgrid(self.x_m, self.y_m)
        over_w = roi.contains(np.stack([xs, ys], axis=-1))
        errors = []
        for index, time_s in enumerate(self.t_s.tolist()):
            cells = over_w & self.valid[index]
            if not (cells.any() and span_s[0] <= time_s <= span_s[1]):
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
