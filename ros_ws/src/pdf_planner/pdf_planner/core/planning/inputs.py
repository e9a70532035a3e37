"""What a planner keeps of its latched inputs between steps, by simulated time: the goal-PDF
snapshots (each valid over [time_s, valid_until_s)) and the obstacles sensed so far."""
from __future__ import annotations

import math

import numpy as np

from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.scenario import Roi


class SnapshotHistory:
    """The last `keep` snapshots f*(., t), so that a queued step still finds the one valid at its
    time."""

    def __init__(self, roi: Roi, *, keep: int) -> None:
        """None yet; snapshots must be over roi."""
        self.roi = roi
        self.keep = keep
        self.entries: list[tuple[float, float, GaussianMixture]] = []

    def __len__(self) -> int:
        return len(self.entries)

    def add(self, mixture: GaussianMixture, *, time_s: float, valid_until_s: float) -> None:
        """Keep a snapshot valid over [time_s, valid_until_s) (one at the same time replaced).

        Raises:
            ValueError: if the validity is empty or the snapshot is over another ROI.
        """
        if math.isnan(valid_until_s) or valid_until_s <= time_s:
            raise ValueError(f'GaussianMixture.valid_until_s: {valid_until_s} is not after '
                             f'time_s {time_s}')
        if (mixture.roi.length_x_m, mixture.roi.length_y_m) != (self.roi.length_x_m,
                                                                self.roi.length_y_m):
            raise ValueError('GaussianMixture: ROI differs from the scenario')
        self.entries = sorted([entry for entry in self.entries if entry[0] != time_s]
                              + [(time_s, valid_until_s, mixture)], key=lambda entry: entry[0])
        self.entries = self.entries[-self.keep:]

    def at(self, time_s: float) -> GaussianMixture | None:
        """The snapshot valid at time_s (the earliest one before any), None to wait."""
        for start_s, until_s, mixture in reversed(self.entries):
            if start_s <= time_s < until_s:
                return mixture
        if self.entries and time_s < self.entries[0][0]:
            return self.entries[0][2]
        return None


class ObstacleMemory:
    """Every obstacle sensed, with the time it was sensed; a map that held more valid entries is
    not undone by a later, shorter one."""

    def __init__(self) -> None:
        """Nothing sensed."""
        self.polygons: dict[int, tuple[float, np.ndarray]] = {}
        self.entries = 0          # the most valid obstacles one map has held
        self.version = 0          # bumped by every obstacle taken
        self._last: tuple[int, float, list[np.ndarray]] | None = None   # (version, time, at)

    def add(self, obstacle_id: int, *, sensed_s: float, vertices: np.ndarray) -> None:
        """Keep (or replace) an obstacle, validated by the caller."""
        self.polygons[obstacle_id] = (sensed_s, vertices)
        self.version += 1

    def map_held(self, valid: int) -> None:
        """A map with this many valid obstacles arrived."""
        self.entries = max(self.entries, valid)

    def at(self, known: int, time_s: float) -> list[np.ndarray] | None:
        """The obstacles sensed by time_s in id order, None to wait: a step that knows of more
        obstacles than a map has brought so far.

        The same obstacles come as the same list, a change as a new one: a planner gives its
        potential the obstacles again only when the list is another. With no obstacle taken
        since the last answer, as many obstacles are the same ones (those sensed by a time are
        among those sensed by any later time), and all of them are all at any later time.
        """
        if self.entries < known:
            return None
        last = self._last if self._last is not None and self._last[0] == self.version else None
        if last is not None and (
                time_s == last[1] or (time_s > last[1] and len(last[2]) == len(self.polygons))):
            return last[2]
        sensed = [vertices for _, (sensed_s, vertices) in sorted(self.polygons.items())
                  if sensed_s <= time_s + 1e-9]
        if last is not None and len(sensed) == len(last[2]):
            sensed = last[2]
        self._last = (self.version, time_s, sensed)
        return sensed
