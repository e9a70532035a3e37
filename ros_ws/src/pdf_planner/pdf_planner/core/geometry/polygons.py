"""Convex-polygon geometry for the C-obstacles of paper eq. 17: validation and signed distance."""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np
from numba import njit

AREA_TOLERANCE_M2 = 1e-6
"""A polygon with less area than this is degenerate."""


def validate_convex_polygon(vertices: np.ndarray, field: str) -> np.ndarray:
    """Return vertices as a finite (k, 2) CCW convex polygon, or raise ValueError naming field.

    Args:
        vertices: (k, 2) polygon vertices [m], counter-clockwise, not closed (k >= 3).
        field: name used in error messages.
    """
    vertices = np.asarray(vertices, dtype=float)
    if vertices.ndim != 2 or vertices.shape[1] != 2 or len(vertices) < 3:
        raise ValueError(f'{field}: expected at least 3 [x, y] vertices, got shape '
                         f'{vertices.shape}')
    if not np.all(np.isfinite(vertices)):
        raise ValueError(f'{field}: contains NaN or inf')
    edges = np.roll(vertices, -1, axis=0) - vertices
    if np.any(np.hypot(edges[:, 0], edges[:, 1]) <= 0.0):
        raise ValueError(f'{field}: repeated vertex')
    area = 0.5 * float(np.sum(vertices[:, 0] * np.roll(vertices[:, 1], -1)
                              - np.roll(vertices[:, 0], -1) * vertices[:, 1]))
    if area <= AREA_TOLERANCE_M2:
        raise ValueError(f'{field}: degenerate or clockwise polygon (signed area {area:g} m^2)')
    turns = edges[:, 0] * np.roll(edges[:, 1], -1) - edges[:, 1] * np.roll(edges[:, 0], -1)
    if np.any(turns < -1e-9 * float(np.max(np.abs(turns)))):
        raise ValueError(f'{field}: not convex')
    return vertices


@njit(cache=True)
def polygon_signed_distance(x: float, y: float, starts: np.ndarray, edges: np.ndarray,
                            lengths2: np.ndarray, normals: np.ndarray, begin: int,
                            end: int) -> tuple[float, float, float]:
    """Signed distance from (x, y) to the convex polygon of edges begin..end-1, and its gradient.

    The edges are stacked as ConvexPolygons keeps them (start vertex, edge vector, squared
    length, unit outward normal). Negative inside; the unit gradient points away from the
    polygon outside and towards its nearest edge inside (that edge's normal on the boundary).
    Compiled (numba): the planner and the simulator ask this for single points every step.
    """
    nearest = math.inf
    edge = begin
    away_x = away_y = 0.0
    inside = True
    for j in range(begin, end):
        relative_x = x - starts[j, 0]
        relative_y = y - starts[j, 1]
        fraction = min(max((relative_x * edges[j, 0] + relative_y * edges[j, 1]) / lengths2[j],
                           0.0), 1.0)
        offset_x = relative_x - fraction * edges[j, 0]
        offset_y = relative_y - fraction * edges[j, 1]
        length = math.sqrt(offset_x * offset_x + offset_y * offset_y)
        if length < nearest:
            nearest, edge, away_x, away_y = length, j, offset_x, offset_y
        if relative_x * normals[j, 0] + relative_y * normals[j, 1] > 0.0:
            inside = False
    if nearest <= 1e-9:
        return (-nearest if inside else nearest), normals[edge, 0], normals[edge, 1]
    sign = -1.0 if inside else 1.0
    return sign * nearest, sign * away_x / nearest, sign * away_y / nearest


@njit(cache=True)
def polygon_distances_within(x: float, y: float, within_m: float, starts: np.ndarray,
                             edges: np.ndarray, lengths2: np.ndarray, normals: np.ndarray,
                             bounds: np.ndarray, centres: np.ndarray,
                             radii: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ConvexPolygons.signed_distances on its stacked arrays (for compiled callers too);
    bounding circles prune."""
    count = len(bounds) - 1
    distances = np.empty(count)
    directions = np.empty((count, 2))
    kept = 0
    for polygon in range(count):
        if math.hypot(x - centres[polygon, 0], y - centres[polygon, 1]) \
                - radii[polygon] > within_m:
            continue
        distance, direction_x, direction_y = polygon_signed_distance(
            x, y, starts, edges, lengths2, normals, bounds[polygon], bounds[polygon + 1])
        if distance <= within_m:
            distances[kept] = distance
            directions[kept, 0] = direction_x
            directions[kept, 1] = direction_y
            kept += 1
    return distances[:kept], directions[:kept]


class ConvexPolygons:
    """A set of convex CCW polygons with all edges stacked for compiled distance queries.

    Edge j of polygon i is row bounds[i] <= j < bounds[i + 1] of starts (its first vertex),
    edges (vector to the next vertex), lengths2 (squared length) and normals (unit, outward);
    centres and radii are the polygons' bounding circles.
    """

    def __init__(self, polygons: Sequence[np.ndarray]) -> None:
        """Validate and stack the polygons (each (k_i, 2) [m], CCW, convex)."""
        checked = [validate_convex_polygon(p, f'polygons[{i}]') for i, p in enumerate(polygons)]
        self.count = len(checked)
        self.bounds = np.cumsum([0] + [len(p) for p in checked]).astype(np.int64)
        if not checked:
            self.starts = np.zeros((0, 2))
            self.edges = np.zeros((0, 2))
            self.normals = np.zeros((0, 2))
            self.centres = np.zeros((0, 2))
            self.radii = np.zeros(0)
            self.lengths2 = np.zeros(0)
            return
        self.starts = np.concatenate(checked)
        self.edges = np.concatenate([np.roll(p, -1, axis=0) - p for p in checked])
        self.lengths2 = np.einsum('ij,ij->i', self.edges, self.edges)
        lengths = np.sqrt(self.lengths2)
        self.normals = (np.stack([self.edges[:, 1], -self.edges[:, 0]], axis=1)
                        / lengths[:, None])
        self.centres = np.array([p.mean(axis=0) for p in checked])
        self.radii = np.array([np.max(np.hypot(*(p - p.mean(axis=0)).T)) for p in checked])

    def signed_distances(self, point: np.ndarray, *,
                         within_m: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance from point to the polygons within within_m, and its gradient.

        Args:
            point: (2,) query position [m].
            within_m: only polygons at most this far are returned (bounding circles prune).

        Returns:
            distances (P',) [m], negative inside, and unit gradients (P', 2) of the signed
            distance (pointing away from the polygon outside, towards its nearest edge inside),
            in polygon order.
        """
        return polygon_distances_within(
            float(point[0]), float(point[1]), float(within_m), self.starts, self.edges,
            self.lengths2, self.normals, self.bounds, self.centres, self.radii)


def segment_distances(points: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Distance from points (..., 2) to segments [starts, ends] (..., 2) that broadcast [m]."""
    direction = ends - starts
    length2 = np.sum(direction * direction, axis=-1)
    along = np.sum((points - starts) * direction, axis=-1) / np.where(length2 > 0, length2, 1.0)
    along = np.clip(along, 0.0, 1.0)
    nearest = starts + along[..., np.newaxis] * direction
    return np.linalg.norm(points - nearest, axis=-1)


def polygon_distances(points_m: np.ndarray, polygon_m: np.ndarray) -> np.ndarray:
    """Signed distance from points (..., 2) to a convex CCW polygon (k, 2): negative inside [m]."""
    points = np.asarray(points_m, dtype=float)
    vertices = np.asarray(polygon_m, dtype=float)
    following = np.roll(vertices, -1, axis=0)
    flat = points.reshape(-1, 1, 2)
    distances = segment_distances(flat, vertices[None], following[None]).min(axis=1)
    edges = following - vertices
    cross = (edges[None, :, 0] * (flat[:, :, 1] - vertices[None, :, 1])
             - edges[None, :, 1] * (flat[:, :, 0] - vertices[None, :, 0]))
    inside = np.all(cross >= 0.0, axis=1)
    return np.where(inside, -distances, distances).reshape(points.shape[:-1])
