"""A planner's cache of the current model (eq. 20): space-time grid windows, interpolated.

The planner needs v(x_j, t_k) at every step for the potential-flow term of eq. 21. Rather than a
service round trip per step, it asks once per window of `horizon_s` simulated seconds for the
current on a `grid_points` x `grid_points` x 2 grid spanning every position the AUV can reach in
that window (it moves at the constant fleet speed over ground), and interpolates trilinearly.
Windows start at t_0 + i horizon_s; window i + 1 is requested once the AUV is half-way through
window i, around its position then, so the grid (and so every heading) depends only on the
mission, not on service latency.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from pdf_planner.core.scenario import Roi, Scenario, as_float, as_int

REACH_MARGIN = 1.2
"""The grid spans this times the distance the AUV can cover at its commanded speed."""


@dataclass(frozen=True)
class CurrentCacheSettings:
    """Scenario `planner.current_horizon_s` and `planner.current_grid_points`."""

    horizon_s: float = 600.0
    grid_points: int = 5

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> CurrentCacheSettings:
        """Validate the two keys (optional); ScenarioError names a bad one."""
        section = scenario.section('planner')
        defaults = cls()
        return cls(
            horizon_s=as_float(section.get('current_horizon_s', defaults.horizon_s),
                               'planner.current_horizon_s', strictly_positive=True),
            grid_points=as_int(section.get('current_grid_points', defaults.grid_points),
                               'planner.current_grid_points', minimum=2))


@dataclass(frozen=True)
class CurrentWindow:
    """The current (u, v) [m/s] on the grid xs x ys x ts, trilinearly interpolated."""

    xs: np.ndarray                 # (nx,) [m], increasing
    ys: np.ndarray                 # (ny,) [m], increasing
    ts: np.ndarray                 # (nt,) [s], increasing
    u: np.ndarray                  # (nt, ny, nx) [m/s] east
    v: np.ndarray                  # (nt, ny, nx) [m/s] north
    _lists: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Keep the grid as Python lists too: `at` runs once per planner step on 2 x 2 x 2
        nodes, where numpy's per-call overhead would cost more than the arithmetic."""
        object.__setattr__(self, '_lists', (self.ts.tolist(), self.ys.tolist(),
                                            self.xs.tolist(), self.u.tolist(), self.v.tolist()))

    def covers(self, point: np.ndarray, time_s: float) -> bool:
        """True if (point, time_s) lies in the grid's box (tolerance 1 m, 1 ms)."""
        return (self.ts[0] - 1e-3 <= time_s <= self.ts[-1] + 1e-3
                and self.xs[0] - 1.0 <= point[0] <= self.xs[-1] + 1.0
                and self.ys[0] - 1.0 <= point[1] <= self.ys[-1] + 1.0)

    def at(self, point: np.ndarray, time_s: float) -> np.ndarray:
        """(2,) current [m/s] at point and time_s, clamped to the grid's box."""
        ts, ys, xs, u, v = self._lists
        (t1, ft), (y1, fy), (x1, fx) = (_bracket(ts, float(time_s)), _bracket(ys, float(point[1])),
                                        _bracket(xs, float(point[0])))
        east = north = 0.0
        for dt, wt in ((0, 1.0 - ft), (1, ft)):
            for dy, wy in ((0, 1.0 - fy), (1, fy)):
                for dx, wx in ((0, 1.0 - fx), (1, fx)):
                    weight = wt * wy * wx
                    if weight:
                        t, y, x = t1 - 1 + dt, y1 - 1 + dy, x1 - 1 + dx
                        east += weight * u[t][y][x]
                        north += weight * v[t][y][x]
        return np.array([east, north])


def _bracket(axis: list[float], value: float) -> tuple[int, float]:
    """The upper index i (1 <= i < len(axis)) of the cell holding value clamped to the axis,
    and value's fraction of the way from axis[i - 1] to axis[i]."""
    value = min(max(value, axis[0]), axis[-1])
    upper = min(max(bisect.bisect_right(axis, value), 1), len(axis) - 1)
    return upper, (value - axis[upper - 1]) / (axis[upper] - axis[upper - 1])


@dataclass(frozen=True)
class WindowRequest:
    """The grid of one window, to be sent as a CurrentVelocity query."""

    index: int                     # window i, covering [t_0 + i H, t_0 + (i + 1) H]
    xs: np.ndarray
    ys: np.ndarray
    ts: np.ndarray

    def query_points(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Flattened x [m], y [m], t [s] of every grid node, in (t, y, x) C order."""
        t, y, x = np.meshgrid(self.ts, self.ys, self.xs, indexing='ij')
        return x.ravel(), y.ravel(), t.ravel()

    def window(self, u: np.ndarray, v: np.ndarray) -> CurrentWindow:
        """The answered window; ValueError if the answer does not fit the grid or is not finite."""
        shape = (len(self.ts), len(self.ys), len(self.xs))
        u, v = np.asarray(u, dtype=float), np.asarray(v, dtype=float)
        if u.size != math.prod(shape) or v.size != math.prod(shape):
            raise ValueError(f'CurrentVelocity response: expected {math.prod(shape)} values, '
                             f'got {u.size} u and {v.size} v')
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(v))):
            raise ValueError('CurrentVelocity response: contains NaN or inf')
        return CurrentWindow(xs=self.xs, ys=self.ys, ts=self.ts, u=u.reshape(shape),
                             v=v.reshape(shape))


def window_index(time_s: float, *, start_s: float, horizon_s: float) -> int:
    """The window i holding time_s."""
    return max(int(math.floor((time_s - start_s) / horizon_s + 1e-9)), 0)


def plan_window(index: int, point: np.ndarray, time_s: float, *, start_s: float,
                settings: CurrentCacheSettings, speed_mps: float, roi: Roi) -> WindowRequest:
    """The grid of window `index` for an AUV at point at time_s (before the window ends).

    The box is centred on point and spans REACH_MARGIN times the distance the AUV covers from
    time_s to the end of the window, clipped to the ROI.
    """
    begin = start_s + index * settings.horizon_s
    end = begin + settings.horizon_s
    reach = REACH_MARGIN * speed_mps * max(end - time_s, settings.horizon_s) + 1.0
    x = min(max(float(point[0]), 0.0), roi.length_x_m)
    y = min(max(float(point[1]), 0.0), roi.length_y_m)
    xs = np.linspace(max(x - reach, 0.0), min(x + reach, roi.length_x_m), settings.grid_points)
    ys = np.linspace(max(y - reach, 0.0), min(y + reach, roi.length_y_m), settings.grid_points)
    return WindowRequest(index=index, xs=xs, ys=ys, ts=np.array([begin, end]))
