"""Convex-polygon geometry for the C-obstacles of paper eq. 17: validation and signed distance."""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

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


class ConvexPolygons:
    """A set of convex CCW polygons with all edges stacked for vectorized distance queries."""

    def __init__(self, polygons: Sequence[np.ndarray]) -> None:
        """Validate and stack the polygons (each (k_i, 2) [m], CCW, convex)."""
        checked = [validate_convex_polygon(p, f'polygons[{i}]') for i, p in enumerate(polygons)]
        self.count = len(checked)
        if not checked:
            self._starts = np.zeros((0, 2))
            self._edges = np.zeros((0, 2))
            self._normals = np.zeros((0, 2))
            self._offsets = np.zeros(0, dtype=int)
            self._owners = np.zeros(0, dtype=int)
            self._centres = np.zeros((0, 2))
            self._radii = np.zeros(0)
            self._lengths2 = np.zeros(0)
            return
        self._starts = np.concatenate(checked)
        self._edges = np.concatenate([np.roll(p, -1, axis=0) - p for p in checked])
        self._lengths2 = np.einsum('ij,ij->i', self._edges, self._edges)
        lengths = np.sqrt(self._lengths2)
        self._normals = (np.stack([self._edges[:, 1], -self._edges[:, 0]], axis=1)
                         / lengths[:, None])
        self._offsets = np.cumsum([0] + [len(p) for p in checked[:-1]])
        self._owners = np.repeat(np.arange(self.count), [len(p) for p in checked])
        self._centres = np.array([p.mean(axis=0) for p in checked])
        self._radii = np.array([np.max(np.hypot(*(p - p.mean(axis=0)).T)) for p in checked])

    def signed_distances(self, point: np.ndarray, *,
                         within_m: float = math.inf) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance from point to the polygons within within_m, and its gradient.

        Args:
            point: (2,) query position [m].
            within_m: only polygons at most this far are returned (bounding circles prune).

        Returns:
            distances (P',) [m], negative inside, and unit gradients (P', 2) of the signed
            distance (pointing away from the polygon outside, towards its nearest edge inside).
        """
        if self.count == 0 or not (
                np.hypot(*(point - self._centres).T) - self._radii <= within_m).any():
            return np.zeros(0), np.zeros((0, 2))
        relative = point - self._starts
        fraction = np.clip(np.einsum('ij,ij->i', relative, self._edges) / self._lengths2,
                           0.0, 1.0)
        away = relative - fraction[:, None] * self._edges
        lengths = np.hypot(away[:, 0], away[:, 1])
        nearest = np.minimum.reduceat(lengths, self._offsets)
        side = np.einsum('ij,ij->i', relative, self._normals)
        inside = np.maximum.reduceat(side, self._offsets) <= 0.0
        candidates = np.where(lengths == nearest[self._owners], np.arange(len(lengths)),
                              len(lengths))
        edge = np.minimum.reduceat(candidates, self._offsets)
        directions = np.where((nearest > 1e-9)[:, None],
                              away[edge] / np.maximum(nearest, 1e-300)[:, None],
                              self._normals[edge])
        distances = np.where(inside, -nearest, nearest)
        directions = np.where((inside & (nearest > 1e-9))[:, None], -directions, directions)
        keep = distances <= within_m
        return distances[keep], directions[keep]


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
