"""Baselines beside the PDF planner: station keeping and density-weighted Lloyd coverage, each
behind the one interface the planner node calls (command, set_obstacles)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numba import njit

from pdf_planner.core.geometry.polygons import polygon_distances
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.planning.potential import LENGTH_SCALE_M, PLANNER_DEFAULTS, PotentialField
from pdf_planner.core.scenario import Roi, Scenario


@dataclass(frozen=True)
class BaselineSettings:
    """The `planner` fields of the baselines."""

    mode: str = PLANNER_DEFAULTS.mode          # pdf (no baseline), static or lloyd
    time_constant_s: float = PLANNER_DEFAULTS.baseline_time_constant_s
    lloyd_cell_m: float = PLANNER_DEFAULTS.lloyd_cell_m

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> BaselineSettings:
        """planner.mode, planner.baseline_time_constant_s, planner.lloyd_cell_m."""
        planner = scenario.settings.planner
        return cls(mode=planner.mode, time_constant_s=planner.baseline_time_constant_s,
                   lloyd_cell_m=planner.lloyd_cell_m)


def approach(position_m: np.ndarray, goal_m: np.ndarray, *, speed_max_mps: float,
             time_constant_s: float) -> tuple[float, float]:
    """Course and speed toward goal: the proportional law p' = (goal - p) / tau, capped at V.

    Cortes et al.'s continuous Lloyd law p' = -k (p - C) with k = 1 / tau, the vehicle's
    speed-over-ground reference clipped to the fleet speed; with goal the AUV's own initial
    point it is the static baseline's station keeping (speed 0 on station, so the current
    pushes it off and the law brings it back).

    Returns:
        course [rad] (ENU, 0 = +x) and speed over ground [m/s].
    """
    offset = np.asarray(goal_m, dtype=float) - np.asarray(position_m, dtype=float)
    distance = float(np.hypot(offset[0], offset[1]))
    if distance == 0.0:
        return 0.0, 0.0
    return (math.atan2(offset[1], offset[0]),
            min(speed_max_mps, distance / time_constant_s))


class LloydCoverage:
    """Density-weighted centroidal Voronoi coverage (Cortes, Martinez, Karatas, Bullo 2004).

    Each AUV's Voronoi cell is restricted to W minus the known obstacles; its f*-weighted
    centroid C_j = integral x f*(x) dx / integral f*(x) dx over the cell is computed on a grid of
    cell centres (f* evaluated once per snapshot). An empty or massless cell has its own point
    as the goal.
    """

    def __init__(self, roi: Roi, *, cell_m: float) -> None:
        """A grid of about cell_m x cell_m cells over W."""
        self.nx = max(2, int(round(roi.length_x_m / cell_m)))
        self.ny = max(2, int(round(roi.length_y_m / cell_m)))
        xs = (np.arange(self.nx) + 0.5) * roi.length_x_m / self.nx
        ys = (np.arange(self.ny) + 0.5) * roi.length_y_m / self.ny
        self.all_points = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        self.free = np.ones(len(self.all_points), dtype=bool)
        self.points = self.all_points.copy()            # the free ones
        self._mixture: GaussianMixture | None = None
        self._density = np.zeros(len(self.all_points))
        self._weights = self._density.copy()            # f* at the free points
        nearest_site(self.points[:1], self.points[:1])  # compiled (or loaded) before a step

    def set_obstacles(self, polygons: Sequence[np.ndarray]) -> None:
        """Drop the grid points inside these (known) obstacles from every cell."""
        self.free = np.ones(len(self.all_points), dtype=bool)
        for polygon in polygons:
            self.free &= polygon_distances(self.all_points, polygon) > 0.0
        self.points = self.all_points[self.free]
        self._weights = self._density[self.free]

    def density(self, mixture: GaussianMixture) -> np.ndarray:
        """f* at the grid points, cached per snapshot."""
        if mixture is not self._mixture:
            self._density = mixture.density(self.all_points)
            self._weights = self._density[self.free]
            self._mixture = mixture
        return self._density

    def centroid(self, index: int, positions_m: np.ndarray,
                 mixture: GaussianMixture) -> np.ndarray:
        """The f*-weighted centroid of AUV index's Voronoi cell among positions (n, 2) [m]."""
        positions = np.ascontiguousarray(positions_m, dtype=float).reshape(-1, 2)
        self.density(mixture)
        mine = nearest_site(self.points, positions) == index
        weights = self._weights[mine]
        mass = float(weights.sum())
        if mass <= 0.0:
            return positions[index].copy()
        return weights @ self.points[mine] / mass


@njit(cache=True)
def nearest_site(points: np.ndarray, sites: np.ndarray) -> np.ndarray:
    """The index of each point's nearest site by squared distance, as np.argmin gives it: the
    first of equals, the first NaN if there is one (the Voronoi labels of a grid, one pass
    instead of a points x sites array)."""
    labels = np.empty(len(points), dtype=np.int64)
    for point in range(len(points)):
        best = np.inf
        label = 0
        for site in range(len(sites)):
            dx = points[point, 0] - sites[site, 0]
            dy = points[point, 1] - sites[site, 1]
            squared = dx ** 2 + dy ** 2
            if squared != squared:
                label = site
                break
            if squared < best:
                best = squared
                label = site
        labels[point] = label
    return labels


def lloyd_steering(position_m: np.ndarray, centroid_m: np.ndarray,
                   obstacle_gradient: np.ndarray) -> np.ndarray:
    """Direction of travel: unit pull toward the centroid (slope 1 per km) minus grad U_obs.

    The same eq.-16 repulsion from obstacles and the ROI walls as the PDF planner (gradient in
    1/m, lengths in km), so the baseline is not lost to collisions the planner would avoid.
    """
    offset = np.asarray(centroid_m, dtype=float) - np.asarray(position_m, dtype=float)
    distance = float(np.hypot(offset[0], offset[1]))
    pull = offset / (distance * LENGTH_SCALE_M) if distance > 0.0 else np.zeros(2)
    return pull - np.asarray(obstacle_gradient, dtype=float)


@dataclass(frozen=True)
class BaselineCommand:
    """A baseline's answer at one step."""

    heading_rad: float             # course, ENU (0 = +x)
    speed_mps: float               # speed over ground
    steering: np.ndarray           # direction of travel it follows (its -grad U) [1/m]
    obstacle_gradient: np.ndarray  # grad U_obs (eqs. 16-17) in it [1/m]


class StationKeeping:
    """The static baseline: each AUV holds the point where it was first seen."""

    def __init__(self, settings: BaselineSettings, *, speed_max_mps: float) -> None:
        """No station yet: the first position commanded is it."""
        self.settings = settings
        self.speed_max_mps = speed_max_mps
        self.home_m: np.ndarray | None = None

    def set_obstacles(self, polygons: Sequence[np.ndarray]) -> None:
        """Station keeping does not look at obstacles."""

    def command(self, auv_id: int, steered_by_id: np.ndarray, mixture: GaussianMixture,
                field: PotentialField, last_heading_rad: float) -> BaselineCommand:
        """Back to the station at most at full speed (approach)."""
        own = steered_by_id[auv_id]
        if self.home_m is None:
            self.home_m = own.copy()
        heading, speed = approach(own, self.home_m, speed_max_mps=self.speed_max_mps,
                                  time_constant_s=self.settings.time_constant_s)
        return BaselineCommand(heading_rad=heading, speed_mps=speed, steering=np.zeros(2),
                               obstacle_gradient=np.zeros(2))


class LloydBaseline:
    """The Lloyd baseline: each AUV heads for the f*-weighted centroid of its Voronoi cell among
    the steered AUVs (an unsteered one's cell goes to the others), off obstacles by eq. 16."""

    def __init__(self, settings: BaselineSettings, roi: Roi, *, speed_max_mps: float) -> None:
        """The Voronoi grid over W."""
        self.settings = settings
        self.speed_max_mps = speed_max_mps
        self.coverage = LloydCoverage(roi, cell_m=settings.lloyd_cell_m)

    def set_obstacles(self, polygons: Sequence[np.ndarray]) -> None:
        """Leave the known obstacles out of every cell."""
        self.coverage.set_obstacles(polygons)

    def command(self, auv_id: int, steered_by_id: np.ndarray, mixture: GaussianMixture,
                field: PotentialField, last_heading_rad: float) -> BaselineCommand:
        """Towards the centroid, slowing within time_constant_s of it (approach)."""
        own = steered_by_id[auv_id]
        ids = np.flatnonzero(np.isfinite(steered_by_id[:, 0]))
        centroid = self.coverage.centroid(int(np.flatnonzero(ids == auv_id)[0]),
                                          steered_by_id[ids], mixture)
        obstacle_gradient = field.obstacle(own)[1]
        steering = lloyd_steering(own, centroid, obstacle_gradient)
        _, speed = approach(own, centroid, speed_max_mps=self.speed_max_mps,
                            time_constant_s=self.settings.time_constant_s)
        heading = (math.atan2(steering[1], steering[0]) if np.any(steering)
                   else last_heading_rad)
        return BaselineCommand(heading_rad=heading, speed_mps=speed, steering=steering,
                               obstacle_gradient=obstacle_gradient)


def baseline_of(settings: BaselineSettings, roi: Roi, *,
                speed_max_mps: float) -> StationKeeping | LloydBaseline | None:
    """The baseline planner.mode names, None for the PDF planner itself."""
    if settings.mode == 'static':
        return StationKeeping(settings, speed_max_mps=speed_max_mps)
    if settings.mode == 'lloyd':
        return LloydBaseline(settings, roi, speed_max_mps=speed_max_mps)
    return None
