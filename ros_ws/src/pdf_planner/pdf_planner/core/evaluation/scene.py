"""What the visualizer draws, in the ROI's local frame: each AUV's status and recent track, the
outline of W and the goal PDF f* on a grid of cells (no rclpy: nodes/visualizer.py turns these
into standard ROS 2 messages)."""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.scenario import Roi

ACTIVE, STALE, INACTIVE = 0, 1, 2
"""An AUV's status: steered by a live planner, its planner stale, out of the mission."""


def auv_status(active: np.ndarray, stale: np.ndarray) -> np.ndarray:
    """Status (ACTIVE, STALE or INACTIVE) of each row of a fleet state."""
    return np.where(~np.asarray(active, dtype=bool), INACTIVE,
                    np.where(np.asarray(stale, dtype=bool), STALE, ACTIVE))


def roi_outline(roi: Roi) -> np.ndarray:
    """The boundary of W as a closed polyline (5, 2) [m]."""
    return np.array([[0.0, 0.0], [roi.length_x_m, 0.0], [roi.length_x_m, roi.length_y_m],
                     [0.0, roi.length_y_m], [0.0, 0.0]])


def closed(polygon_m: np.ndarray) -> np.ndarray:
    """A polygon's vertices (k, 2) with the first repeated at the end (a closed polyline)."""
    polygon = np.asarray(polygon_m, dtype=float)
    return np.vstack([polygon, polygon[:1]])


def segments(tracks_m: np.ndarray) -> np.ndarray:
    """The segments (k, 2, 2) joining consecutive points of tracks (points, n, 2) [m], for a
    line list: one marker for every track."""
    tracks = np.asarray(tracks_m, dtype=float)
    if len(tracks) < 2:
        return np.zeros((0, 2, 2))
    return np.stack([tracks[:-1], tracks[1:]], axis=2).reshape(-1, 2, 2)


def outline_segments(polylines_m: list[np.ndarray]) -> np.ndarray:
    """The segments (k, 2, 2) of closed polylines (each (m, 2) [m])."""
    pairs = [np.stack([line[:-1], line[1:]], axis=1) for line in polylines_m if len(line) > 1]
    return np.concatenate(pairs) if pairs else np.zeros((0, 2, 2))


class TrackHistory:
    """Every AUV's positions over the last keep_s seconds, a point every sample_s at most."""

    def __init__(self, keep_s: float, *, sample_s: float = 0.0) -> None:
        """No sample yet."""
        self.keep_s = keep_s
        self.sample_s = sample_s
        self._samples: deque[tuple[float, np.ndarray]] = deque()

    def add(self, time_s: float, positions_m: np.ndarray) -> bool:
        """Take the fleet's positions (n, 2) [m] at time_s unless the last point taken is less
        than sample_s older; forget those older than keep_s (all of them if time went back: a
        restarted simulator). Returns whether the tracks changed."""
        if self._samples and time_s < self._samples[-1][0]:
            self._samples.clear()
        if self._samples and time_s < self._samples[-1][0] + self.sample_s:
            return False
        self._samples.append((time_s, np.array(positions_m, dtype=float)))
        while self._samples[0][0] < time_s - self.keep_s:
            self._samples.popleft()
        return True

    def tracks(self) -> np.ndarray:
        """(samples, n, 2) positions, oldest first, of the samples of the AUVs' current count."""
        if not self._samples:
            return np.zeros((0, 0, 2))
        count = len(self._samples[-1][1])
        return np.stack([positions for _, positions in self._samples
                         if len(positions) == count])


def density_grid(mixture: GaussianMixture, roi: Roi, *, cell_m: float
                 ) -> tuple[np.ndarray, float]:
    """f* on near-square cells of about cell_m over W, scaled to 0-100 (an occupancy grid's
    values, 100 at the maximum); rows from y = 0 up, columns from x = 0 east (the layout of
    nav_msgs/OccupancyGrid). Returns the (rows, columns) int8 values and the cell size [m]."""
    columns = max(1, math.ceil(roi.length_x_m / cell_m))
    size_m = roi.length_x_m / columns
    rows = max(1, math.ceil(roi.length_y_m / size_m))
    xs = (np.arange(columns) + 0.5) * size_m
    ys = (np.arange(rows) + 0.5) * size_m
    density = mixture.density(np.stack(np.meshgrid(xs, ys), axis=-1))
    peak = float(density.max())
    scaled = np.zeros_like(density) if peak <= 0.0 else np.round(100.0 * density / peak)
    return scaled.astype(np.int8), size_m
