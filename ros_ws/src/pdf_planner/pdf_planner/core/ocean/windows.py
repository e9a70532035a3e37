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

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from numba import njit

from pdf_planner.core.scenario import Roi, Scenario
from pdf_planner.core.scenario.settings import PlannerSettings

REACH_MARGIN = 1.2
"""The grid spans this times the distance the AUV can cover at its commanded speed."""


@dataclass(frozen=True)
class CurrentCacheSettings:
    """planner.current_horizon_s and planner.current_grid_points."""

    horizon_s: float = PlannerSettings().current_horizon_s
    grid_points: int = PlannerSettings().current_grid_points

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> CurrentCacheSettings:
        """The two fields of the scenario's planner section."""
        planner = scenario.settings.planner
        return cls(horizon_s=planner.current_horizon_s, grid_points=planner.current_grid_points)


@dataclass(frozen=True)
class CurrentWindow:
    """The current (u, v) [m/s] on the grid xs x ys x ts, trilinearly interpolated."""

    xs: np.ndarray                 # (nx,) [m], increasing
    ys: np.ndarray                 # (ny,) [m], increasing
    ts: np.ndarray                 # (nt,) [s], increasing
    u: np.ndarray                  # (nt, ny, nx) [m/s] east
    v: np.ndarray                  # (nt, ny, nx) [m/s] north
    _grids: tuple = field(init=False, repr=False, compare=False)
    _box: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        """Keep the grid as contiguous float arrays for the compiled interpolation, and its box
        with covers' tolerance (1 ms, 1 m) as floats (asked of every planner at every step)."""
        object.__setattr__(self, '_grids', tuple(
            np.ascontiguousarray(values, dtype=np.float64)
            for values in (self.ts, self.ys, self.xs, self.u, self.v)))
        ts, ys, xs = (values.tolist() for values in self._grids[:3])
        object.__setattr__(self, '_box', (ts[0] - 1e-3, ts[-1] + 1e-3, xs[0] - 1.0,
                                          xs[-1] + 1.0, ys[0] - 1.0, ys[-1] + 1.0))

    def covers(self, point: np.ndarray, time_s: float) -> bool:
        """True if (point, time_s) lies in the grid's box (tolerance 1 m, 1 ms)."""
        x, y = point.tolist()
        return self._inside(x, y, time_s)

    def _inside(self, x: float, y: float, time_s: float) -> bool:
        t_low, t_high, x_low, x_high, y_low, y_high = self._box
        return t_low <= time_s <= t_high and x_low <= x <= x_high and y_low <= y <= y_high

    def at(self, point: np.ndarray, time_s: float) -> tuple[float, float]:
        """The current (u, v) [m/s] at point and time_s, clamped to the grid's box (a tuple:
        every planner asks each step, and the potential reads the two floats)."""
        x, y = point.tolist()
        return _trilinear(*self._grids, float(time_s), y, x)

    def at_if_covered(self, x: float, y: float, time_s: float) -> tuple[float, float] | None:
        """at((x, y), time_s) where covers says the point lies in the box, else None: the
        planner's one call a step, on the point's floats."""
        if not self._inside(x, y, time_s):
            return None
        return _trilinear(*self._grids, float(time_s), y, x)


@njit(cache=True)
def _trilinear(ts: np.ndarray, ys: np.ndarray, xs: np.ndarray, u: np.ndarray, v: np.ndarray,
               time_s: float, y: float, x: float) -> tuple[float, float]:
    """(u, v) at (time_s, y, x), trilinear in the (t, y, x) grid, clamped to its box."""
    t1, ft = _bracket(ts, time_s)
    y1, fy = _bracket(ys, y)
    x1, fx = _bracket(xs, x)
    east = north = 0.0
    for dt in range(2):
        wt = ft if dt else 1.0 - ft
        for dy in range(2):
            wy = fy if dy else 1.0 - fy
            for dx in range(2):
                weight = wt * wy * (fx if dx else 1.0 - fx)
                if weight != 0.0:
                    east += weight * u[t1 - 1 + dt, y1 - 1 + dy, x1 - 1 + dx]
                    north += weight * v[t1 - 1 + dt, y1 - 1 + dy, x1 - 1 + dx]
    return east, north


@njit(cache=True)
def _bracket(axis: np.ndarray, value: float) -> tuple[int, float]:
    """The upper index i (1 <= i < len(axis)) of the cell holding value clamped to the axis,
    and value's fraction of the way from axis[i - 1] to axis[i]."""
    value = min(max(value, axis[0]), axis[-1])
    upper = min(max(np.searchsorted(axis, value, side='right'), 1), len(axis) - 1)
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


class CurrentWindowClient:
    """A planner's side of the current service: which window to ask for and when, what to plan
    on meanwhile; the transport (a ROS service call) is the caller's `send`.

    Window i is asked for when a step falls in it and it is not held (or has not been asked for
    already), and window i + 1 once the AUV is half-way through window i (prefetch). A request
    the service could not take (send returns False) or left unanswered for request_timeout_s is
    sent again by retry(); windows two older than the newest asked for are dropped. A step that
    has waited current_timeout_s is planned on the last window held, clamped (or zero current),
    until the service answers again (fallback). Times are wall seconds from `clock`.
    """

    def __init__(self, settings: CurrentCacheSettings, *, start_s: float, end_s: float,
                 speed_mps: float, roi: Roi, send: Callable[[WindowRequest], bool],
                 current_timeout_s: float, request_timeout_s: float,
                 clock: Callable[[], float]) -> None:
        """No window held or asked for yet."""
        self.settings = settings
        self.start_s = start_s
        self.end_s = end_s
        self.speed_mps = speed_mps
        self.roi = roi
        self.send = send
        self.current_timeout_s = current_timeout_s
        self.request_timeout_s = request_timeout_s
        self.clock = clock
        self.windows: dict[int, CurrentWindow] = {}
        self.requested: dict[int, WindowRequest] = {}
        self.in_flight: dict[int, float] = {}
        self.wait_since_s: float | None = None
        self.outage = False

    def _plan(self, index: int, point: np.ndarray, time_s: float) -> WindowRequest:
        return plan_window(index, point, time_s, start_s=self.start_s, settings=self.settings,
                           speed_mps=self.speed_mps, roi=self.roi)

    def current_at(self, point: np.ndarray, time_s: float) -> tuple[float, float] | None:
        """v(point, time_s) [m/s] from the windows held, None (the window asked for) to wait;
        a step served from a window ends the wait that fallback times."""
        index = window_index(time_s, start_s=self.start_s, horizon_s=self.settings.horizon_s)
        window = self.windows.get(index)
        if window is not None:
            x, y = point.tolist()
            current = window.at_if_covered(x, y, time_s)
            if current is not None:
                self.wait_since_s = None
                if time_s >= self.start_s + (index + 0.5) * self.settings.horizon_s:
                    self.prefetch(index + 1, point, time_s)
                return current
        if index in self.requested and (window is None or index in self.in_flight):
            return None
        self.windows.pop(index, None)
        self.request(self._plan(index, point, time_s))
        return None

    def prefetch(self, index: int, point: np.ndarray, time_s: float) -> None:
        """Ask for window index ahead of time, around the AUV's position now."""
        if index in self.requested or time_s >= self.end_s:
            return
        self.request(self._plan(index, point, time_s))

    def request(self, plan: WindowRequest) -> None:
        """Ask for one window (sent again by retry if the service cannot take it now)."""
        self.requested[plan.index] = plan
        for old in [index for index in self.requested if index < plan.index - 1]:
            self.requested.pop(old)
            self.windows.pop(old, None)
        self._send(plan)

    def _send(self, plan: WindowRequest) -> None:
        if self.send(plan):
            self.in_flight[plan.index] = self.clock()

    def retry(self) -> None:
        """Send again every window asked for that is neither held nor recently sent."""
        for index, plan in list(self.requested.items()):
            sent_s = self.in_flight.get(index)
            if index not in self.windows and (
                    sent_s is None or self.clock() - sent_s > self.request_timeout_s):
                self._send(plan)

    def answered(self, plan: WindowRequest, u: Sequence[float],
                 v: Sequence[float]) -> str | None:
        """Keep an answered window; the message to log if this ends an outage.

        Raises:
            ValueError: if the answer does not fit the window (it is asked for again).
        """
        self.in_flight.pop(plan.index, None)
        if self.requested.get(plan.index) is not plan:
            return None
        self.windows[plan.index] = plan.window(u, v)
        self.wait_since_s = None
        if self.outage:
            self.outage = False
            return f'current service back: window {plan.index} received'
        return None

    def refused(self, plan: WindowRequest) -> None:
        """The service answered plan with a refusal: ask again at the next retry."""
        self.in_flight.pop(plan.index, None)

    def fallback(self, point: np.ndarray,
                 time_s: float) -> tuple[tuple[float, float] | None, str | None]:
        """The current to plan a step on once it has waited current_timeout_s (the last window's,
        clamped, or zero), None before; and the message to log when the outage begins."""
        now_s = self.clock()
        if self.wait_since_s is None:
            self.wait_since_s = now_s
        if not self.outage and now_s - self.wait_since_s < self.current_timeout_s:
            return None, None
        latest = max(self.windows, default=None)
        message = None
        if not self.outage:
            self.outage = True
            source = 'zero current' if latest is None else f'cached window {latest}'
            message = (f'current service silent for {now_s - self.wait_since_s:.1f} s: '
                       f'planning on the {source} until it answers')
        return ((0.0, 0.0) if latest is None else self.windows[latest].at(point, time_s),
                message)
