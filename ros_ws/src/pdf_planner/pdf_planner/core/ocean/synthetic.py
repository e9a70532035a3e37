"""The synthetic shelf flow: along-shelf mean current, M2 tide and drifting eddies, a plausible
ground truth off New Jersey where no data are given."""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import njit

from pdf_planner.core.ocean.field import points_and_times
from pdf_planner.core.scenario.settings import ShelfFlowParams


def _unit_toward(heading_deg: float) -> np.ndarray:
    """Unit vector (east, north) of a direction given clockwise from north."""
    heading = math.radians(heading_deg)
    return np.array([math.sin(heading), math.cos(heading)])


class SyntheticShelfOcean:
    """A plausible shelf flow: along-shelf mean current + M2 tidal ellipse + drifting eddies.

    The mean current flows toward mean_heading_deg and strengthens offshore (to its left when
    facing down-shelf on the US East Coast) with a tanh profile, the tide is spatially uniform,
    and each eddy is a Gaussian vortex u_theta(r) = V (r / R) exp((1 - r^2 / R^2) / 2), peaking
    at V for r = R. The three parts are divergence-free. Eddy centres, senses, sizes and the
    tidal phase are drawn from the seed, so the field is deterministic.
    """

    def __init__(self, *, length_x_m: float, length_y_m: float, seed: int,
                 params: ShelfFlowParams | None = None) -> None:
        self.params = params or ShelfFlowParams()
        self.seed = int(seed)
        p = self.params
        rng = np.random.default_rng(self.seed)
        self._centre = np.array([0.5 * length_x_m, 0.5 * length_y_m])
        self._along = _unit_toward(p.mean_heading_deg)
        self._cross = np.array([-self._along[1], self._along[0]])  # offshore, left of along
        half_width_m = 0.5 * (abs(self._cross[0]) * length_x_m + abs(self._cross[1]) * length_y_m)
        self._inv_half_width = 1.0 / half_width_m
        self._omega = 2.0 * math.pi / p.tide_period_s
        self._tide_phase = float(rng.uniform(0.0, 2.0 * math.pi))
        major = _unit_toward(p.tide_heading_deg)
        self._tide_major = p.tide_major_mps * major
        self._tide_minor = p.tide_minor_mps * np.array([-major[1], major[0]])
        self._eddy_start, radii = self._place_eddies(rng, length_x_m, length_y_m)
        senses = rng.choice([-1.0, 1.0], size=p.eddy_count)
        speeds = p.eddy_speed_mps * rng.uniform(0.7, 1.0, size=p.eddy_count)
        self._eddy_gain = senses * speeds / radii   # u = gain * (-dy, dx) * exp(0.5 - r^2 / R^2)
        self._eddy_half_inv_r2 = 0.5 / radii ** 2
        self._eddy_drift = p.eddy_drift_mps * self._along

    def _place_eddies(self, rng: np.random.Generator, length_x_m: float,
                      length_y_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Eddy centres in W, 2.5 nominal radii apart when they fit, and their radii."""
        p = self.params
        radii = p.eddy_radius_m * rng.uniform(0.8, 1.2, size=p.eddy_count)
        low = np.minimum([0.5 * p.eddy_radius_m] * 2, [0.5 * length_x_m, 0.5 * length_y_m])
        high = np.array([length_x_m, length_y_m]) - low
        centres: list[np.ndarray] = []
        for _ in range(1000):
            if len(centres) == p.eddy_count:
                break
            candidate = rng.uniform(low, high)
            if all(np.hypot(*(candidate - c)) >= 2.5 * p.eddy_radius_m for c in centres):
                centres.append(candidate)
        while len(centres) < p.eddy_count:
            centres.append(rng.uniform(low, high))
        return np.array(centres).reshape(p.eddy_count, 2), radii

    def describe(self) -> str:
        """Data-source line for model metadata."""
        return f'synthetic shelf flow, seed {self.seed}, {self.params}'

    def data_source(self) -> dict[str, Any]:
        """The data source for summary.json."""
        return {'source': 'synthetic', 'description': self.describe()}

    def velocity(self, points: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """Current [m/s] (N, 2) at points (N, 2) [m] at times t [s], scalar or (N,).

        At one time (the simulator's every step) the mean current's shear and the tide are
        evaluated here and the rest by _flow_at_time; at per-point times all in numpy."""
        points, times = points_and_times(points, t)
        p = self.params
        offshore = (points - self._centre) @ self._cross
        shear = np.tanh(offshore * self._inv_half_width)
        phase = self._omega * times - self._tide_phase
        if times.ndim == 0:
            cosine, sine = math.cos(phase), math.sin(phase)
            major, minor = self._tide_major, self._tide_minor
            return _flow_at_time(points, shear, p.mean_speed_mps, p.mean_shear_fraction,
                                 self._along, cosine * major[0] + sine * minor[0],
                                 cosine * major[1] + sine * minor[1], self._eddy_start,
                                 float(times), self._eddy_drift, self._eddy_gain,
                                 self._eddy_half_inv_r2)
        speed = p.mean_speed_mps * (1.0 + p.mean_shear_fraction * shear)
        result = speed[:, None] * self._along
        result += (np.cos(phase)[:, None] * self._tide_major
                   + np.sin(phase)[:, None] * self._tide_minor)
        centres = self._eddy_start + times[:, None, None] * self._eddy_drift
        offset = points[:, None, :] - centres                          # (N, K, 2)
        weight = self._eddy_gain * np.exp(
            0.5 - (offset * offset).sum(axis=2) * self._eddy_half_inv_r2)
        swirl = np.einsum('nk,nki->ni', weight, offset)
        result[:, 0] -= swirl[:, 1]
        result[:, 1] += swirl[:, 0]
        return result


@njit(cache=True)
def _flow_at_time(points: np.ndarray, shear: np.ndarray, mean_speed_mps: float,
                  shear_fraction: float, along: np.ndarray, tide_x: float, tide_y: float,
                  eddy_start: np.ndarray, time_s: float, eddy_drift: np.ndarray,
                  eddy_gain: np.ndarray, eddy_half_inv_r2: np.ndarray) -> np.ndarray:
    """SyntheticShelfOcean.velocity at one time, compiled: the sheared mean current (shear the
    tanh of the offshore distance), the tide (tide_x, tide_y) and the eddies, each operation
    in the order of the numpy form (the eddy swirl summed from 0 over the eddies in turn)."""
    result = np.empty((points.shape[0], 2))
    for point in range(points.shape[0]):
        speed = mean_speed_mps * (1.0 + shear_fraction * shear[point])
        swirl_x = swirl_y = 0.0
        for eddy in range(eddy_gain.shape[0]):
            offset_x = points[point, 0] - (eddy_start[eddy, 0] + time_s * eddy_drift[0])
            offset_y = points[point, 1] - (eddy_start[eddy, 1] + time_s * eddy_drift[1])
            weight = eddy_gain[eddy] * math.exp(
                0.5 - (offset_x * offset_x + offset_y * offset_y) * eddy_half_inv_r2[eddy])
            swirl_x += weight * offset_x
            swirl_y += weight * offset_y
        result[point, 0] = (speed * along[0] + tide_x) - swirl_y
        result[point, 1] = (speed * along[1] + tide_y) + swirl_x
    return result
