"""Local minima of eq. 21: detect a trapped AUV, escape by filling the minimum or a random walk.

The paper (Secs. I, IV) escapes local minima by "filling" them and following a new local path,
or by a random walk. Per AUV:

* detection, over a sliding window of `window_steps` steps: the AUV is stuck when it makes no
  progress (net displacement below `progress_ratio` times the path length, which also catches
  oscillation) while the obstacle/boundary force opposes the PDF attraction (window means with
  g_obs . g_att <= -opposition_ratio |g_att|^2), and it is not on station: an AUV near a mode
  of f* (|grad log f*| r < station_tolerance at the window centroid) is where it should be, and
  equilibria of the PDF against the current or the peers are the trade-offs eq. 21 asks for;
* filling (Barraquand and Latombe's numerical-potential filling): the static landscape
  w_f U_att + U_obs is sampled on a `fill_cell_m` grid within `fill_radius_m`, the basin of the
  trap is flooded best-first from its floor until a cell lower than the floor (another basin,
  past the lowest saddle) is reached, and the AUV follows that path; since it then resumes
  gradient descent below the trap's floor it does not fall back into it;
* random walk: when the flood finds no exit within the grid, or the gradient vanishes (eq. 22
  undefined), the AUV holds a random heading, mirrored away from the obstacle, for `kick_steps`.

Randomness comes only from a numpy Generator seeded with (scenario seed, auv_id): deterministic.
"""
from __future__ import annotations

import heapq
import math
from typing import NamedTuple

import numpy as np

from pdf_planner.core.planning.potential import PotentialField
from pdf_planner.core.scenario.settings import EscapeParams

FILL_MARGIN = 1e-2
"""A flooded cell must lie below the trap's floor by this fraction of what the trap's attraction
changes U by over one cell, so the margin is in the attraction's own units: eq. 15 alone is
~1e-7 per cell far from the modes, a far field ~0.2."""


def flood_exit(values: np.ndarray, start: tuple[int, int], *,
               margin: float) -> list[tuple[int, int]] | None:
    """Fill the basin of `start` best-first and return the cell path out of it, or None.

    Args:
        values: (ny, nx) potential on a grid.
        start: (row, column) cell to start from.
        margin: how far below the floor a cell must be to end the fill (U units).

    Returns:
        Cells from start down to the basin floor, then over the lowest saddle to the first cell
        below the floor by margin; None if the basin fills the whole grid.
    """
    rows, columns = values.shape
    neighbours = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]
    path = [start]
    while True:
        row, column = path[-1]
        lower = min(((values[row + dr, column + dc], (row + dr, column + dc))
                     for dr, dc in neighbours
                     if 0 <= row + dr < rows and 0 <= column + dc < columns),
                    default=(math.inf, None))
        if lower[0] >= values[row, column]:
            break
        path.append(lower[1])
    floor_cell = path[-1]
    floor = values[floor_cell]
    parents: dict[tuple[int, int], tuple[int, int] | None] = {floor_cell: None}
    heap = [(floor, floor_cell)]
    while heap:
        value, cell = heapq.heappop(heap)
        if value < floor - margin:
            route = []
            while cell is not None:
                route.append(cell)
                cell = parents[cell]
            return path + route[::-1][1:]
        row, column = cell
        for dr, dc in neighbours:
            near = (row + dr, column + dc)
            if 0 <= near[0] < rows and 0 <= near[1] < columns and near not in parents:
                parents[near] = cell
                heapq.heappush(heap, (values[near], near))
    return None


class EscapeAction(NamedTuple):
    """What the escape decides at one step (a named tuple: built at every step)."""

    heading_rad: float | None      # heading overriding eq. 22, None to follow -grad U
    stuck: bool                    # a local minimum was detected at this step


class LocalMinimumEscape:
    """Per-AUV detector of local minima of eq. 21 and their escape (filling, random walk)."""

    def __init__(self, params: EscapeParams, *, fov_radius_m: float, speed_mps: float,
                 seed: int, auv_id: int) -> None:
        """Empty window, no escape under way; randomness seeded by (seed, auv_id)."""
        self.params = params
        self.fov_radius_m = fov_radius_m
        self.speed_mps = speed_mps
        self._rng = np.random.default_rng([seed, auv_id])
        self._reset_window()
        self._waypoints = np.zeros((0, 2))
        self._escape_pull = 0.0
        self._deadline_s = -math.inf
        self._kick_left = 0
        self._kick_heading = 0.0
        self.traps: list[np.ndarray] = []

    @property
    def escaping(self) -> bool:
        """True while a fill path or a random-walk kick overrides eq. 22."""
        return self._kick_left > 0 or len(self._waypoints) > 0

    def update(self, point: np.ndarray, time_s: float, *, attraction_gradient: np.ndarray,
               obstacle_gradient: np.ndarray, repulsion_gradient: np.ndarray,
               total_gradient: np.ndarray, field: PotentialField) -> EscapeAction:
        """Record one step and decide the escape.

        Args:
            point: (2,) AUV position [m].
            time_s: simulated time [s].
            attraction_gradient: grad (w_f U_att) [1/m] at point.
            obstacle_gradient: grad U_obs [1/m] at point.
            repulsion_gradient: grad sum U_rep [1/m] at point.
            total_gradient: grad U of eq. 21 [1/m] at point.
            field: the AUV's potential (its static part is flooded when trapped).
        """
        self._record(point, attraction_gradient, obstacle_gradient)
        stuck = False
        if not self.escaping:
            if not (total_gradient[0] or total_gradient[1]):
                self._start_kick(np.zeros(2))
            elif self._is_stuck(field):
                stuck = True
                self._escape(point, time_s, field)
        if self._kick_left > 0:
            self._kick_left -= 1
            return EscapeAction(self._kick_heading, stuck)
        if not len(self._waypoints):
            return EscapeAction(None, stuck)
        return EscapeAction(self._follow(point, time_s, obstacle_gradient + repulsion_gradient),
                            stuck)

    def _reset_window(self) -> None:
        """Empty the sliding window: ring buffers (Python floats: a step records one sample)
        with running sums, of positions (window_steps + 1 of them) and of the step lengths,
        attraction and obstacle gradients (window_steps)."""
        size = self.params.window_steps
        self._positions = [(0.0, 0.0)] * (size + 1)
        self._samples = [(0.0, 0.0, 0.0, 0.0, 0.0)] * size
        self._position_sum = (0.0, 0.0)
        self._step_sum = 0.0
        self._gradient_sums = (0.0, 0.0, 0.0, 0.0)     # attraction x, y, obstacle x, y
        self._count = 0
        self._means: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def _record(self, point: np.ndarray, attraction: np.ndarray, obstacle: np.ndarray) -> None:
        size = self.params.window_steps
        count = self._count
        x, y = float(point[0]), float(point[1])
        step = 0.0
        if count:
            previous_x, previous_y = self._positions[(count - 1) % (size + 1)]
            step = math.hypot(x - previous_x, y - previous_y)
        gone_x, gone_y = self._positions[count % (size + 1)]
        gone_step, gone_ax, gone_ay, gone_ox, gone_oy = self._samples[count % size]
        ax, ay, ox, oy = (float(attraction[0]), float(attraction[1]), float(obstacle[0]),
                          float(obstacle[1]))
        sum_x, sum_y = self._position_sum
        self._position_sum = (sum_x + x - gone_x, sum_y + y - gone_y)
        self._step_sum += step - gone_step
        sum_ax, sum_ay, sum_ox, sum_oy = self._gradient_sums
        self._gradient_sums = (sum_ax + ax - gone_ax, sum_ay + ay - gone_ay,
                               sum_ox + ox - gone_ox, sum_oy + oy - gone_oy)
        self._positions[count % (size + 1)] = (x, y)
        self._samples[count % size] = (step, ax, ay, ox, oy)
        self._count += 1
        self._means = None

    def _window_means(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centroid of the window's positions and means of its attraction and obstacle
        gradients, kept until the next sample (the stuck test and the loiter's holding test
        both read them at a step)."""
        if self._means is None:
            size = self.params.window_steps
            sum_x, sum_y = self._position_sum
            sum_ax, sum_ay, sum_ox, sum_oy = self._gradient_sums
            self._means = (np.array((sum_x / (size + 1), sum_y / (size + 1))),
                           np.array((sum_ax / size, sum_ay / size)),
                           np.array((sum_ox / size, sum_oy / size)))
        return self._means

    def _no_progress(self, field: PotentialField) -> bool:
        """Whether the window is full and the AUV's net displacement over it is below
        progress_ratio times its path length."""
        size = self.params.window_steps
        if self._count <= size or field.mixture is None:
            return False
        newest = self._positions[(self._count - 1) % (size + 1)]
        oldest = self._positions[self._count % (size + 1)]
        path = self._step_sum
        return path > 0.0 and math.dist(newest, oldest) < self.params.progress_ratio * path

    def holding(self, field: PotentialField) -> np.ndarray | None:
        """The centroid [m] of the window when the AUV holds station there: no progress over
        the window, the centroid on station (the loiter's station point, core.loiter); None
        otherwise or while escaping."""
        if self.escaping or not self._no_progress(field):
            return None
        centre = self._window_means()[0]
        return centre if field.on_station(centre, self.params.station_tolerance) else None

    def _is_stuck(self, field: PotentialField) -> bool:
        if not self._no_progress(field):
            return False
        centre, attraction, obstacle = self._window_means()
        pull = float(attraction @ attraction)
        if pull == 0.0 or float(obstacle @ attraction) > -self.params.opposition_ratio * pull:
            return False
        return not field.on_station(centre, self.params.station_tolerance)

    def _escape(self, point: np.ndarray, time_s: float, field: PotentialField) -> None:
        """Flood the trap's basin and follow the path out, or kick if there is none."""
        centre, attraction, _ = self._window_means()
        self.traps.append(centre)
        self._escape_pull = self.params.escape_gain * float(np.linalg.norm(attraction))
        away = -np.array(self._gradient_sums[2:])
        self._reset_window()
        cell = self.params.fill_cell_m
        reach = self.params.fill_radius_m
        roi = field.roi
        xs = np.arange(max(point[0] - reach, 0.5 * cell), min(point[0] + reach, roi.length_x_m),
                       cell)
        ys = np.arange(max(point[1] - reach, 0.5 * cell), min(point[1] + reach, roi.length_y_m),
                       cell)
        if len(xs) < 2 or len(ys) < 2:
            self._start_kick(away)
            return
        grid = np.stack(np.meshgrid(xs, ys), axis=-1)
        values = field.static_values(grid.reshape(-1, 2)).reshape(grid.shape[:2])
        start = (int(np.argmin(np.abs(ys - point[1]))), int(np.argmin(np.abs(xs - point[0]))))
        margin = FILL_MARGIN * float(np.linalg.norm(attraction)) * cell
        route = flood_exit(values, start, margin=margin)
        if route is None:
            self._start_kick(away)
            return
        self._waypoints = np.array([grid[row, column] for row, column in route])
        length = float(np.sum(np.hypot(*np.diff(self._waypoints, axis=0).T)))
        self._deadline_s = time_s + 2.0 * (length + cell) / self.speed_mps

    def _follow(self, point: np.ndarray, time_s: float,
                avoidance_gradient: np.ndarray) -> float | None:
        """Heading along the fill path, still pushed off obstacles and peers; None when done."""
        cell = self.params.fill_cell_m
        while len(self._waypoints) and math.dist(point, self._waypoints[0]) < cell:
            self._waypoints = self._waypoints[1:]
        if not len(self._waypoints) or time_s > self._deadline_s:
            self._waypoints = np.zeros((0, 2))
            return None
        offset = self._waypoints[0] - point
        force = self._escape_pull * offset / float(np.linalg.norm(offset)) - avoidance_gradient
        return math.atan2(force[1], force[0])

    def _start_kick(self, away: np.ndarray) -> None:
        """Random heading for kick_steps steps, mirrored so it does not point against `away`."""
        angle = float(self._rng.uniform(-math.pi, math.pi))
        direction = np.array([math.cos(angle), math.sin(angle)])
        norm = float(np.linalg.norm(away))
        if norm > 0.0:
            normal = away / norm
            along = float(direction @ normal)
            if along < 0.0:
                direction = direction - 2.0 * along * normal
        self._kick_heading = math.atan2(direction[1], direction[0])
        self._kick_left = self.params.kick_steps
