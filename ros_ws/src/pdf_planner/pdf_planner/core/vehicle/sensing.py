"""Online obstacle sensing (paper Sec. II: obstacles known when sensed) and collision checks."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numba import njit
from scipy.spatial import cKDTree

from pdf_planner.core.geometry.polygons import ConvexPolygons, validate_convex_polygon
from pdf_planner.core.scenario import Roi, Scenario

OBSTACLE = 'obstacle'
"""Event kind: an AUV inside an obstacle grown by the AUV radius (a C-obstacle, eq. 17)."""
AUV = 'auv'
"""Event kind: two AUVs closer than the collision distance."""
BOUNDARY = 'boundary'
"""Event kind: an AUV outside the ROI W."""

SCREEN_MARGIN = 1e-6
"""The compiled screens (_near_boxes, _near_pairs) widen their ranges by this fraction, so that
they pass every case the exact numpy tests could accept, whatever their rounding."""


@dataclass(frozen=True)
class CollisionEvent:
    """The onset of one collision condition.

    kind is OBSTACLE, AUV or BOUNDARY; other is the obstacle index, the other AUV's index (the
    larger of the pair) or -1; distance_m is the signed distance to the obstacle (negative
    inside), the AUV-AUV distance, or how far outside W the AUV is.
    """

    kind: str
    auv: int
    other: int
    distance_m: float


def checked_polygons(polygons: Sequence[np.ndarray], roi: Roi | None,
                     field: str) -> list[np.ndarray]:
    """Validate convex CCW polygons (geometry.validate_convex_polygon) and, given roi, inside W."""
    checked = []
    for index, polygon in enumerate(polygons):
        name = f'{field}[{index}]'
        vertices = validate_convex_polygon(polygon, name)
        if roi is not None and not np.all(roi.contains(vertices)):
            raise ValueError(f'{name}: vertices outside the ROI W = [0, {roi.length_x_m:g}] x '
                             f'[0, {roi.length_y_m:g}] m')
        checked.append(vertices)
    return checked


def scenario_polygons(scenario: Scenario) -> list[np.ndarray]:
    """The obstacles.polygons_m of a scenario, validated inside its ROI."""
    polygons = [np.array(polygon, dtype=float)
                for polygon in scenario.settings.obstacles.polygons_m]
    return checked_polygons(polygons, scenario.roi, 'obstacles.polygons_m')


def scenario_obstacles_m(scenario: Scenario) -> list[np.ndarray]:
    """The ground-truth obstacle polygons [m] of a scenario (obstacles.polygons_m), [] if none."""
    return [np.array(polygon, dtype=float) for polygon in scenario.settings.obstacles.polygons_m]


class _Obstacles:
    """Validated polygons with bounding boxes: a cheap lower bound on the distance for culling."""

    def __init__(self, polygons: Sequence[np.ndarray], roi: Roi | None, field: str) -> None:
        checked = checked_polygons(polygons, roi, field)
        self.count = len(checked)
        self.shapes = ConvexPolygons(checked)
        self._low = np.array([p.min(axis=0) for p in checked]).reshape(-1, 2)
        self._high = np.array([p.max(axis=0) for p in checked]).reshape(-1, 2)
        self.every = np.ones(self.count, dtype=bool)

    def near(self, positions: np.ndarray, rows: np.ndarray, columns: np.ndarray,
             range_m: float) -> bool:
        """Whether a position of the rows (True) may lie within range_m of the bounding box of
        one of the columns (True): _near_boxes."""
        return _near_boxes(positions, rows, self._low, self._high, columns, range_m)

    def box_distances(self, positions: np.ndarray) -> np.ndarray:
        """(n, P) distances [m] from each position to each polygon's bounding box (<= true)."""
        outside = np.maximum(np.maximum(self._low[None] - positions[:, None],
                                        positions[:, None] - self._high[None]), 0.0)
        return np.hypot(outside[..., 0], outside[..., 1])


@njit(cache=True)
def _near_boxes(positions: np.ndarray, rows: np.ndarray, low: np.ndarray, high: np.ndarray,
                columns: np.ndarray, range_m: float) -> bool:
    """Whether a position of the rows (True) may lie within range_m of a bounding box of the
    columns (True): a compiled screen before _Obstacles.box_distances, squared distances
    against a range widened by SCREEN_MARGIN (no square root, no (n, P) temporaries)."""
    reach = range_m * (1.0 + SCREEN_MARGIN)
    for row in range(positions.shape[0]):
        if not rows[row]:
            continue
        for box in range(low.shape[0]):
            if not columns[box]:
                continue
            outside_x = max(max(low[box, 0] - positions[row, 0],
                                positions[row, 0] - high[box, 0]), 0.0)
            outside_y = max(max(low[box, 1] - positions[row, 1],
                                positions[row, 1] - high[box, 1]), 0.0)
            if outside_x * outside_x + outside_y * outside_y <= reach * reach:
                return True
    return False


@njit(cache=True)
def _near_pairs(positions: np.ndarray, rows: np.ndarray, range_m: float) -> bool:
    """Whether two positions of the rows (True) may be within range_m of each other: a compiled
    screen before the k-d tree's pair query, with SCREEN_MARGIN as in _near_boxes."""
    reach = range_m * (1.0 + SCREEN_MARGIN)
    count = positions.shape[0]
    for first in range(count):
        if not rows[first]:
            continue
        for second in range(first + 1, count):
            if not rows[second]:
                continue
            offset_x = positions[first, 0] - positions[second, 0]
            offset_y = positions[first, 1] - positions[second, 1]
            if offset_x * offset_x + offset_y * offset_y <= reach * reach:
                return True
    return False


@njit(cache=True)
def _any_outside(positions: np.ndarray, rows: np.ndarray, length_x_m: float,
                 length_y_m: float) -> bool:
    """Whether a position of the rows (True) lies outside W = [0, L1] x [0, L2] (the complement
    of Roi.contains)."""
    for row in range(positions.shape[0]):
        if rows[row] and not (positions[row, 0] >= 0.0 and positions[row, 0] <= length_x_m
                              and positions[row, 1] >= 0.0 and positions[row, 1] <= length_y_m):
            return True
    return False


def _positions(positions: np.ndarray) -> np.ndarray:
    positions = np.asarray(positions, dtype=float)
    if positions.ndim != 2 or positions.shape[1] != 2:
        raise ValueError(f'positions: expected (n, 2), got shape {positions.shape}')
    return positions


class ObstacleSensor:
    """Obstacles become known when an AUV comes within sensing range (paper Sec. II, Sec. V)."""

    def __init__(self, polygons: Sequence[np.ndarray], sensing_range_m: float, *,
                 roi: Roi | None = None) -> None:
        """Args: polygons (k, 2) CCW convex [m]; sensing_range_m > 0; roi to check them in W."""
        if not np.isfinite(sensing_range_m) or sensing_range_m <= 0.0:
            raise ValueError(f'sensing_range_m: must be finite and > 0, got {sensing_range_m!r}')
        self._obstacles = _Obstacles(polygons, roi, 'polygons')
        self.sensing_range_m = float(sensing_range_m)
        self._known = np.zeros(self._obstacles.count, dtype=bool)

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> ObstacleSensor:
        """Obstacles and obstacles.sensing_range_m of a scenario."""
        return cls(scenario_polygons(scenario), scenario.settings.obstacles.sensing_range_m,
                   roi=scenario.roi)

    @property
    def known(self) -> np.ndarray:
        """(P,) bool: obstacles sensed so far."""
        return self._known.copy()

    def update(self, positions: np.ndarray) -> list[tuple[int, int]]:
        """Sense from the AUV positions; report each newly known obstacle once.

        Args:
            positions: (n, 2) AUV positions [m] (pass only the AUVs that sense).

        Returns:
            (obstacle_index, auv_index) for obstacles first within range now, by obstacle index,
            credited to the closest AUV.
        """
        positions = _positions(positions)
        if not self._obstacles.near(positions, np.ones(len(positions), dtype=bool), ~self._known,
                                    self.sensing_range_m):
            return []           # no position, no unknown obstacle or none within range
        unknown = np.flatnonzero(~self._known)
        near = self._obstacles.box_distances(positions)[:, unknown] <= self.sensing_range_m
        candidates = np.flatnonzero(near.any(axis=1))
        if len(candidates) == 0:
            return []
        distances = np.array([self._obstacles.shapes.signed_distances(positions[j])[0]
                              for j in candidates])[:, unknown]
        distances = np.maximum(distances, 0.0)
        found = []
        for column, obstacle in enumerate(unknown):
            closest = int(np.argmin(distances[:, column]))
            if distances[closest, column] <= self.sensing_range_m:
                self._known[obstacle] = True
                found.append((int(obstacle), int(candidates[closest])))
        return found


class CollisionMonitor:
    """Detect AUV-obstacle, AUV-AUV and leaving-W collisions, each reported once per onset."""

    def __init__(self, polygons: Sequence[np.ndarray], roi: Roi, collision_distance_m: float,
                 auv_radius_m: float) -> None:
        """Args: polygons (k, 2) CCW convex in W [m]; roi W; AUV-AUV distance, AUV radius [m]."""
        for name, value in (('collision_distance_m', collision_distance_m),
                            ('auv_radius_m', auv_radius_m)):
            if not np.isfinite(value) or value < 0.0:
                raise ValueError(f'{name}: must be finite and >= 0, got {value!r}')
        self._obstacles = _Obstacles(polygons, roi, 'polygons')
        self.roi = roi
        self.collision_distance_m = float(collision_distance_m)
        self.auv_radius_m = float(auv_radius_m)
        self._ongoing: set[tuple[str, int, int]] = set()

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> CollisionMonitor:
        """Obstacles, obstacles.collision_distance_m and planner.auv_radius_m of a scenario."""
        settings = scenario.settings
        return cls(scenario_polygons(scenario), scenario.roi,
                   settings.obstacles.collision_distance_m, settings.planner.auv_radius_m)

    def check(self, positions: np.ndarray, active: np.ndarray) -> list[CollisionEvent]:
        """Events whose condition holds now and did not at the previous check.

        Args:
            positions: (n, 2) AUV positions [m].
            active: (n,) bool; inactive AUVs are ignored (a condition of theirs ends).
        """
        positions = _positions(positions)
        active = np.asarray(active, dtype=bool)
        if active.shape != (len(positions),):
            raise ValueError(f'active: expected shape ({len(positions)},), got {active.shape}')
        obstacles, roi = self._obstacles, self.roi
        obstacle_near = obstacles.near(positions, active, obstacles.every, self.auv_radius_m)
        auv_near = _near_pairs(positions, active, self.collision_distance_m)
        outside = _any_outside(positions, active, roi.length_x_m, roi.length_y_m)
        if not (obstacle_near or auv_near or outside or self._ongoing):
            return []
        found: dict[tuple[str, int, int], float] = {}
        indices = np.flatnonzero(active)
        points = positions[indices]
        if obstacle_near and len(points):
            near = obstacles.box_distances(points) <= self.auv_radius_m
            for row in np.flatnonzero(near.any(axis=1)):
                signed = obstacles.shapes.signed_distances(points[row])[0]
                for obstacle in np.flatnonzero(signed < self.auv_radius_m):
                    found[(OBSTACLE, int(indices[row]), int(obstacle))] = float(signed[obstacle])
        if auv_near and len(points) > 1:
            pairs = cKDTree(points).query_pairs(self.collision_distance_m, output_type='ndarray')
            for first, second in pairs:
                gap = float(np.hypot(*(points[first] - points[second])))
                if gap < self.collision_distance_m:
                    found[(AUV, int(indices[min(first, second)]),
                           int(indices[max(first, second)]))] = gap
        if outside:
            limit = np.array([roi.length_x_m, roi.length_y_m])
            outside_by = np.maximum(np.maximum(-points, points - limit), 0.0)
            excess = np.hypot(outside_by[:, 0], outside_by[:, 1])
            for row in np.flatnonzero(~roi.contains(points)):
                found[(BOUNDARY, int(indices[row]), -1)] = float(excess[row])
        events = [CollisionEvent(kind=kind, auv=auv, other=other, distance_m=distance)
                  for (kind, auv, other), distance in sorted(found.items())
                  if (kind, auv, other) not in self._ongoing]
        self._ongoing = set(found)
        return events
