"""Goals on the goal PDF for the `goals` attraction: n points picked from f*, one per AUV.

The attraction of eq. 15 vanishes a few sigma from the modes of f*, orders of magnitude below the
current's term, so a fleet far from f* never feels it. The `goals` attraction gives every AUV a
point of f* to head for:

* picking (the likelihood update of eqs. 13-14 with the goals as the sensors): the maximum of f*
  on a grid over the free part of W is the first goal; a disk of radius `exclusion_m` around it
  is cut out of f* (L = 0), and the maximum of what is left is the next, until there is one
  goal per steered AUV. This is the deterministic form of sampling a sensor from f* and
  downgrading the mass of its FOV (Sec. IV); cells within `clearance_m` of a known C-obstacle
  or of the ROI walls are never goals, so no goal sits where eqs. 16-17 push the AUV off;
* assignment: the steered AUVs (ordered by id) and the goals (in picking order) are matched by
  the Hungarian method on squared distances (scipy's linear_sum_assignment, ties broken by
  index), which minimizes the sum of squared travel distances and keeps the straight paths
  from crossing (Turpin, Michael and Kumar's CAPT, 2014).

Every planner computes the same goals from the same FleetState and snapshot, so the fleet agrees
without a message of its own. Both are redone when the snapshot, the known obstacles or the set
of steered AUVs changes: once per snapshot in a mission, not per step.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numba import njit

from pdf_planner.core.geometry.polygons import polygon_distances
from pdf_planner.core.density.mixture import FAR_FIELD_MIN_WEIGHT, GaussianMixture
from pdf_planner.core.scenario import Roi
from pdf_planner.core.scenario.settings import GoalSettings


@njit(cache=True)
def _pick_greedy(values: np.ndarray, xs: np.ndarray, ys: np.ndarray, count: int,
                 exclusion_m: float) -> np.ndarray:
    """count cells of values (ny, nx), each the largest left once the disks of radius
    exclusion_m around the earlier picks are cut out; cells with values < 0 are never picked.
    When no positive value is left, the largest of the cells not yet picked is taken (more
    AUVs than disks fit in the free area)."""
    remaining = values.copy()
    taken = np.zeros(values.shape, dtype=np.bool_)
    picks = np.empty((count, 2))
    rows, columns = values.shape
    span_x = int(math.ceil(exclusion_m / (xs[1] - xs[0]))) if columns > 1 else 0
    span_y = int(math.ceil(exclusion_m / (ys[1] - ys[0]))) if rows > 1 else 0
    for pick in range(count):
        best, best_row, best_column = 0.0, -1, -1
        for row in range(rows):
            for column in range(columns):
                if remaining[row, column] > best:
                    best, best_row, best_column = remaining[row, column], row, column
        if best_row < 0:
            best = -1.0
            for row in range(rows):
                for column in range(columns):
                    if values[row, column] >= 0.0 and not taken[row, column] \
                            and values[row, column] > best:
                        best, best_row, best_column = values[row, column], row, column
        if best_row < 0:
            return picks[:pick]
        taken[best_row, best_column] = True
        remaining[best_row, best_column] = 0.0
        goal_x, goal_y = xs[best_column], ys[best_row]
        picks[pick, 0], picks[pick, 1] = goal_x, goal_y
        for row in range(max(0, best_row - span_y), min(rows, best_row + span_y + 1)):
            for column in range(max(0, best_column - span_x),
                                min(columns, best_column + span_x + 1)):
                if math.hypot(xs[column] - goal_x, ys[row] - goal_y) <= exclusion_m \
                        and remaining[row, column] > 0.0:
                    remaining[row, column] = 0.0
    return picks


class GoalAssignment:
    """The goals of the steered AUVs for one snapshot, and which AUV heads for which."""

    def __init__(self, settings: GoalSettings, roi: Roi) -> None:
        """A grid of about cell_m cells over W; no obstacle known, no goal yet."""
        self.settings = settings
        self.roi = roi
        nx = max(2, int(round(roi.length_x_m / settings.cell_m)))
        ny = max(2, int(round(roi.length_y_m / settings.cell_m)))
        self.xs = (np.arange(nx) + 0.5) * roi.length_x_m / nx
        self.ys = (np.arange(ny) + 0.5) * roi.length_y_m / ny
        self.points = np.stack(np.meshgrid(self.xs, self.ys), axis=-1)
        clear = settings.clearance_m
        self._inside = ((self.points[..., 0] >= clear)
                        & (self.points[..., 0] <= roi.length_x_m - clear)
                        & (self.points[..., 1] >= clear)
                        & (self.points[..., 1] <= roi.length_y_m - clear))
        self.allowed = self._inside.copy()
        self._polygons: list[np.ndarray] = []
        self._density: tuple[GaussianMixture | None, np.ndarray] = (None, np.zeros(0))
        self._mixture: GaussianMixture | None = None   # what the goals were computed for
        self._unsteered = b''                           # and for whom: NaN rows, as bytes
        self._steered: np.ndarray | None = None         # the last read-only positions given
        self.goals = np.zeros((0, 2))
        self.goal_by_id: dict[int, np.ndarray] = {}

    def set_obstacles(self, polygons: Sequence[np.ndarray], *, grown_by_m: float) -> None:
        """Keep goals clearance_m off these known obstacles grown by grown_by_m (C-obstacles);
        the same set again changes nothing."""
        polygons = [np.asarray(polygon, dtype=float) for polygon in polygons]
        if len(polygons) == len(self._polygons) and all(
                np.array_equal(new, old) for new, old in zip(polygons, self._polygons)):
            return
        self._polygons = polygons
        self.allowed = self._inside.copy()
        for polygon in polygons:
            self.allowed &= (polygon_distances(self.points, polygon)
                             > self.settings.clearance_m + grown_by_m)
        self._mixture = None

    def density(self, mixture: GaussianMixture) -> np.ndarray:
        """f* on the grid (ny, nx) from its components of weight over FAR_FIELD_MIN_WEIGHT,
        computed once per snapshot."""
        if self._density[0] is not mixture:
            self._density = (mixture, mixture.density(self.points,
                                                      min_weight=FAR_FIELD_MIN_WEIGHT))
        return self._density[1]

    def pick(self, mixture: GaussianMixture, count: int) -> np.ndarray:
        """count goals (count, 2) [m] in picking order: greedy maxima of f* with the disks of
        the earlier goals cut out, on the free cells (fewer if W has fewer free cells)."""
        values = np.where(self.allowed, self.density(mixture), -1.0)
        return _pick_greedy(values, self.xs, self.ys, count, self.settings.exclusion_m)

    def update(self, mixture: GaussianMixture, steered_by_id: np.ndarray) -> None:
        """Goals for the AUVs whose rows of steered_by_id (fleet_count, 2) [m] are finite,
        assigned by minimum total squared distance; kept while nothing they depend on changed
        (the same read-only array again, as the planners of a process share: not looked at).
        """
        if mixture is self._mixture and steered_by_id is self._steered:
            return
        self._steered = None if steered_by_id.flags.writeable else steered_by_id
        unsteered = np.isnan(steered_by_id[:, 0])
        if mixture is self._mixture and unsteered.tobytes() == self._unsteered:
            return
        from scipy.optimize import linear_sum_assignment   # here: only goal planners import it
        self._mixture, self._unsteered = mixture, unsteered.tobytes()
        ids = np.flatnonzero(~unsteered)
        self.goals = self.pick(mixture, len(ids))
        self.goal_by_id = {}
        if not len(self.goals):
            return
        positions = steered_by_id[ids]
        squared = ((positions[:, None, :] - self.goals[None, :, :]) ** 2).sum(axis=-1)
        rows, columns = linear_sum_assignment(squared)
        self.goal_by_id = {int(ids[row]): self.goals[column].copy()
                           for row, column in zip(rows, columns)}

    def forget(self) -> None:
        """Assign the goals again at the next update, whatever it is for."""
        self._mixture = None

    def goal_of(self, auv_id: int) -> np.ndarray | None:
        """The goal [m] assigned to auv_id, None if it has none."""
        return self.goal_by_id.get(auv_id)
