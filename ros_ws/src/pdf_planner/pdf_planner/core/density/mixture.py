"""Time-varying Gaussian mixture of paper eq. 9, its components truncated to W and normalized.

Each component moves between key frames (its mean and covariance linear in time between them),
or, with `mixture.drift: current`, drifts with the ocean: its mean is the first key frame's,
carried by the scenario's current (core.ocean.advect) to key frames every `drift_step_s`, its
covariance still the key frames' (a drifting target's growing uncertainty, say)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
from numba import njit
from scipy.special import ndtr, owens_t

from pdf_planner.core.ocean.field import OceanField, advect
from pdf_planner.core.ocean.source import ocean_from_scenario
from pdf_planner.core.scenario import Roi, Scenario, ScenarioError
from pdf_planner.core.scenario.settings import ComponentSettings, MixtureSettings, choices_of

WEIGHT_SUM_TOLERANCE = 1e-6
"""How far from 1 the weights of a snapshot may sum before they are rejected."""

MIN_SAMPLING_MASS = 1e-4
"""Rejection sampling of a component with less mass inside W than this would take too long."""

MIN_COMPONENT_MASS = 1e-12
"""A component with less probability than this inside W cannot be normalized there."""

DRIFT_MODES = choices_of(MixtureSettings, 'drift')
"""mixture.drift: the components move between their key frames, or with the current."""

FAR_FIELD_MIN_WEIGHT = 1e-3
"""Components lighter than this do not steer the far-field attractions (core.potential's
log_density, core.goals): far from every mode log-sum-exp follows the nearest component however
light, and a weight of 1e-11 left by the optimizer would place goals."""


def _bivariate_cdf(h: np.ndarray, k: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """Standard bivariate normal CDF Phi_2(h, k; rho), vectorized, exact via Owen's T function.

    Uses Owen (1956): Phi_2 = Phi(h)/2 + Phi(k)/2 - T(h, a_h) - T(k, a_k) - beta, accurate to
    about 1e-15 for |rho| < 1.
    """
    h = np.where(h == 0.0, 1e-300, h)
    k = np.where(k == 0.0, 1e-300, k)
    root = np.sqrt(1.0 - rho * rho)
    with np.errstate(over='ignore', divide='ignore'):
        a_h = (k - rho * h) / (h * root)
        a_k = (h - rho * k) / (k * root)
    beta = np.where((h > 0.0) == (k > 0.0), 0.0, 0.5)
    return 0.5 * ndtr(h) + 0.5 * ndtr(k) - owens_t(h, a_h) - owens_t(k, a_k) - beta


def rectangle_masses(means: np.ndarray, covariances: np.ndarray, roi: Roi) -> np.ndarray:
    """Probability that each (untruncated) Gaussian component puts inside W.

    Args:
        means: (m, 2) component means [m].
        covariances: (m, 2, 2) component covariances [m^2].
        roi: the rectangle W = [0, L1] x [0, L2].

    Returns:
        (m,) masses in (0, 1], exact to about 1e-14 (bivariate normal CDF by Owen's T).
    """
    sx = np.sqrt(covariances[:, 0, 0])
    sy = np.sqrt(covariances[:, 1, 1])
    rho = covariances[:, 0, 1] / (sx * sy)
    x_lo, x_hi = (0.0 - means[:, 0]) / sx, (roi.length_x_m - means[:, 0]) / sx
    y_lo, y_hi = (0.0 - means[:, 1]) / sy, (roi.length_y_m - means[:, 1]) / sy
    mass = (_bivariate_cdf(x_hi, y_hi, rho) - _bivariate_cdf(x_lo, y_hi, rho)
            - _bivariate_cdf(x_hi, y_lo, rho) + _bivariate_cdf(x_lo, y_lo, rho))
    return np.clip(mass, 0.0, 1.0)


def check_covariances(covariances: np.ndarray, field: str) -> None:
    """Raise ValueError naming field unless every (2, 2) matrix is finite, symmetric and PD."""
    if covariances.ndim != 3 or covariances.shape[1:] != (2, 2):
        raise ValueError(f'{field}: expected (m, 2, 2) matrices, got shape {covariances.shape}')
    if not np.all(np.isfinite(covariances)):
        raise ValueError(f'{field}: contains NaN or inf')
    for index, matrix in enumerate(covariances):
        scale = max(abs(matrix[0, 0]), abs(matrix[1, 1]), 1e-300)
        if abs(matrix[0, 1] - matrix[1, 0]) > 1e-9 * scale:
            raise ValueError(f'{field}[{index}]: not symmetric')
        det = matrix[0, 0] * matrix[1, 1] - matrix[0, 1] * matrix[1, 0]
        if matrix[0, 0] <= 0.0 or det <= 1e-12 * scale * scale:
            raise ValueError(f'{field}[{index}]: not positive definite')


@njit(cache=True)
def density_and_gradient_at(x: float, y: float, means: np.ndarray, precisions: np.ndarray,
                            scales: np.ndarray, weights: np.ndarray, length_x_m: float,
                            length_y_m: float) -> tuple[float, float, float]:
    """f_x and its gradient at one point (x, y): GaussianMixture.density_and_gradient compiled
    (numba) for the planner, which asks it once per AUV and step.

    Component i is scales[i] exp(-(x - mu_i)' precisions[i] (x - mu_i) / 2), 0 outside W.
    """
    if not (0.0 <= x <= length_x_m and 0.0 <= y <= length_y_m):
        return 0.0, 0.0, 0.0
    density = gradient_x = gradient_y = 0.0
    for i in range(len(weights)):
        dx = x - means[i, 0]
        dy = y - means[i, 1]
        slope_x = precisions[i, 0, 0] * dx + precisions[i, 0, 1] * dy
        slope_y = precisions[i, 1, 0] * dx + precisions[i, 1, 1] * dy
        value = weights[i] * scales[i] * math.exp(-0.5 * (dx * slope_x + dy * slope_y))
        density += value
        gradient_x -= value * slope_x
        gradient_y -= value * slope_y
    return density, gradient_x, gradient_y


@njit(cache=True)
def _density_at_points(points: np.ndarray, means: np.ndarray, precisions: np.ndarray,
                       scales: np.ndarray, weights: np.ndarray, min_weight: float,
                       length_x_m: float, length_y_m: float) -> np.ndarray:
    """f_x at points (P, 2) over the components of weight min_weight or more, 0 excluded (0
    outside W): GaussianMixture.density compiled, without numpy's temporary (m, P) arrays."""
    values = np.zeros(len(points))
    for i in range(len(weights)):
        if weights[i] == 0.0 or weights[i] < min_weight:
            continue
        p00, p01, p10, p11 = (precisions[i, 0, 0], precisions[i, 0, 1], precisions[i, 1, 0],
                              precisions[i, 1, 1])
        factor = weights[i] * scales[i]
        for point in range(len(points)):
            x, y = points[point, 0], points[point, 1]
            if not (0.0 <= x <= length_x_m and 0.0 <= y <= length_y_m):
                continue
            dx, dy = x - means[i, 0], y - means[i, 1]
            values[point] += factor * math.exp(
                -0.5 * (dx * (p00 * dx + p01 * dy) + dy * (p10 * dx + p11 * dy)))
    return values


class GaussianMixture:
    """One snapshot of eq. 9: sum_i w_i f_i(x) with each f_i a Gaussian truncated to W.

    Every component is renormalized by its exact mass inside W, so f_x integrates to 1 over W
    and is 0 outside (the paper's requirement f_i = 0 for x not in W).
    """

    def __init__(self, *, means: np.ndarray, covariances: np.ndarray, weights: np.ndarray,
                 roi: Roi) -> None:
        """Validate and store the components.

        Args:
            means: (m, 2) component means [m], inside W.
            covariances: (m, 2, 2) symmetric positive-definite covariances [m^2].
            weights: (m,) mixing proportions in [0, 1] summing to 1 (within 1e-6; renormalized).
            roi: the region of interest W.

        Raises:
            ValueError: naming the offending argument.
        """
        means = np.array(means, dtype=float)
        covariances = np.array(covariances, dtype=float)
        weights = np.array(weights, dtype=float)
        if means.ndim != 2 or means.shape[1] != 2 or len(means) < 1:
            raise ValueError(f'means: expected shape (m, 2) with m >= 1, got {means.shape}')
        count = len(means)
        if not np.all(np.isfinite(means)):
            raise ValueError('means: contains NaN or inf')
        if not np.all(roi.contains(means)):
            outside = int(np.flatnonzero(~roi.contains(means))[0])
            raise ValueError(f'means[{outside}]: {means[outside].tolist()} lies outside the ROI')
        if covariances.shape != (count, 2, 2):
            raise ValueError(f'covariances: expected shape ({count}, 2, 2), '
                             f'got {covariances.shape}')
        check_covariances(covariances, 'covariances')
        if weights.shape != (count,):
            raise ValueError(f'weights: expected shape ({count},), got {weights.shape}')
        if not np.all(np.isfinite(weights)):
            raise ValueError('weights: contains NaN or inf')
        if np.any(weights < 0.0) or np.any(weights > 1.0 + WEIGHT_SUM_TOLERANCE):
            raise ValueError(f'weights: each must be in [0, 1], got {weights.tolist()}')
        if abs(weights.sum() - 1.0) > WEIGHT_SUM_TOLERANCE:
            raise ValueError(f'weights: must sum to 1, got {weights.sum():.9g}')
        masses = rectangle_masses(means, covariances, roi)
        if np.any(masses < MIN_COMPONENT_MASS):
            index = int(np.argmin(masses))
            raise ValueError(f'covariances[{index}]: component has no mass inside the ROI')
        self.means = means
        self.covariances = covariances
        self.weights = weights / weights.sum()
        self.roi = roi
        self.masses = masses
        self.precisions = np.linalg.inv(covariances)
        determinants = np.linalg.det(covariances)
        self.scales = 1.0 / (2.0 * math.pi * np.sqrt(determinants) * masses)

    @property
    def component_count(self) -> int:
        """Number m of mixture components."""
        return len(self.means)

    def _slopes_and_densities(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sigma_i^-1 (x - mu_i) as (m, ..., 2) and the truncated f_i(x) as (m, ...)."""
        points = np.asarray(points, dtype=float)
        lead = (-1,) + (1,) * (points.ndim - 1)
        dx = points[..., 0] - self.means[:, 0].reshape(lead)
        dy = points[..., 1] - self.means[:, 1].reshape(lead)
        slope_x = self.precisions[:, 0, 0].reshape(lead) * dx + \
            self.precisions[:, 0, 1].reshape(lead) * dy
        slope_y = self.precisions[:, 1, 0].reshape(lead) * dx + \
            self.precisions[:, 1, 1].reshape(lead) * dy
        values = self.scales.reshape(lead) * np.exp(-0.5 * (dx * slope_x + dy * slope_y))
        values = values * self.roi.contains(points)
        slopes = np.empty(dx.shape + (2,))
        slopes[..., 0], slopes[..., 1] = slope_x, slope_y
        return slopes, values

    def component_densities(self, points: np.ndarray) -> np.ndarray:
        """Truncated, W-normalized component densities f_i(x) (eq. 9), shape (m, ...)."""
        return self._slopes_and_densities(points)[1]

    def density(self, points: np.ndarray, *, min_weight: float = 0.0) -> np.ndarray:
        """Mixture density f_x(x) of eq. 9 at points (..., 2) [1/m^2]; 0 outside W.

        Components lighter than min_weight are left out (none by default); those of weight 0,
        as an optimized snapshot often has, add nothing and are skipped.
        """
        points = np.asarray(points, dtype=float)
        flat = np.ascontiguousarray(points.reshape(-1, 2))
        return _density_at_points(flat, self.means, self.precisions, self.scales, self.weights,
                                  min_weight, self.roi.length_x_m,
                                  self.roi.length_y_m).reshape(points.shape[:-1])

    def gradient(self, points: np.ndarray) -> np.ndarray:
        """Analytic gradient d f_x / d x at points (..., 2) [1/m^3]; 0 outside W."""
        return self.density_and_gradient(points)[1]

    def density_and_gradient(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """f_x (...,) and d f_x / d x (..., 2) at points (..., 2), in one pass over the components.

        d f_i / d x = -f_i(x) Sigma_i^-1 (x - mu_i) for each Gaussian component of eq. 9.
        A single point (2,) goes through the compiled density_and_gradient_at.
        """
        points = np.asarray(points, dtype=float)
        if points.shape == (2,):
            density, gradient_x, gradient_y = density_and_gradient_at(
                points[0], points[1], self.means, self.precisions, self.scales, self.weights,
                self.roi.length_x_m, self.roi.length_y_m)
            return np.float64(density), np.array([gradient_x, gradient_y])
        slopes, values = self._slopes_and_densities(points)
        return (self._weighted_sum(values),
                -self._weighted_sum(values[..., np.newaxis] * slopes))

    def _weighted_sum(self, per_component: np.ndarray) -> np.ndarray:
        """sum_i w_i a_i over the leading (m) axis: np.tensordot(w, a, 1)'s product, without its
        Python overhead (it dominates for the planner's single points)."""
        flat = per_component.reshape(len(self.weights), -1)
        return np.dot(self.weights[np.newaxis], flat).reshape(per_component.shape[1:])

    def grid_points(self, nx: int, ny: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cell centres of an nx x ny grid on W: xs (nx,), ys (ny,), points (ny, nx, 2) [m]."""
        if nx < 1 or ny < 1:
            raise ValueError(f'grid: nx and ny must be >= 1, got {nx} x {ny}')
        xs = (np.arange(nx) + 0.5) * (self.roi.length_x_m / nx)
        ys = (np.arange(ny) + 0.5) * (self.roi.length_y_m / ny)
        points = np.stack(np.meshgrid(xs, ys), axis=-1)
        return xs, ys, points

    def grid(self, nx: int, ny: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Density at the cell centres of an nx x ny grid: xs (nx,), ys (ny,), values (ny, nx)."""
        xs, ys, points = self.grid_points(nx, ny)
        return xs, ys, self.density(points)

    def sample(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """Draw count points (count, 2) [m] from f_x.

        Each point picks component i with probability w_i, then redraws from that Gaussian until
        it falls in W (sampling the truncated f_i exactly).

        Raises:
            ValueError: if a drawn component has less than MIN_SAMPLING_MASS inside W.
        """
        labels = rng.choice(self.component_count, size=count, p=self.weights)
        if np.any(self.masses[labels] < MIN_SAMPLING_MASS):
            index = int(labels[np.argmin(self.masses[labels])])
            raise ValueError(f'covariances[{index}]: too little mass inside the ROI '
                             f'({self.masses[index]:.2g}) to sample by rejection')
        factors = np.linalg.cholesky(self.covariances)
        points = np.empty((count, 2))
        pending = np.arange(count)
        while len(pending):
            draws = self.means[labels[pending]] + np.einsum(
                'nij,nj->ni', factors[labels[pending]], rng.standard_normal((len(pending), 2)))
            inside = self.roi.contains(draws)
            points[pending[inside]] = draws[inside]
            pending = pending[~inside]
        return points

    def with_weights(self, weights: np.ndarray) -> GaussianMixture:
        """The same components with other mixing proportions."""
        return GaussianMixture(means=self.means, covariances=self.covariances, weights=weights,
                               roi=self.roi)


@dataclass(frozen=True)
class ComponentKeyFrames:
    """Key frames of one moving component: means and covariances linear in time between them."""

    times_s: np.ndarray        # (F,) strictly increasing [s]
    means_m: np.ndarray        # (F, 2) [m]
    covariances_m2: np.ndarray  # (F, 2, 2) [m^2]

    def at(self, time_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Mean and covariance at time_s, linearly interpolated, held constant outside the frames.

        A convex combination of positive-definite matrices is positive definite, and of means
        inside the (convex) ROI stays inside it.
        """
        times = self.times_s
        if time_s <= times[0] or len(times) == 1:
            return self.means_m[0], self.covariances_m2[0]
        if time_s >= times[-1]:
            return self.means_m[-1], self.covariances_m2[-1]
        upper = int(np.searchsorted(times, time_s, side='right'))
        fraction = (time_s - times[upper - 1]) / (times[upper] - times[upper - 1])
        mean = (1.0 - fraction) * self.means_m[upper - 1] + fraction * self.means_m[upper]
        covariance = ((1.0 - fraction) * self.covariances_m2[upper - 1]
                      + fraction * self.covariances_m2[upper])
        return mean, covariance


def collocation_times(start_s: float, end_s: float, count: int) -> np.ndarray:
    """The paper's M equally spaced collocation times t_k = t_0 + k (t_f - t_0) / M, k = 1..M."""
    return start_s + (end_s - start_s) * np.arange(1, count + 1) / count


class MixtureSchedule:
    """The time-varying mixture of eq. 9: key-framed components and weights w_ik at times t_k."""

    def __init__(self, *, roi: Roi, components: Sequence[ComponentKeyFrames],
                 times_s: np.ndarray, weights: np.ndarray) -> None:
        """Validate and store the schedule.

        Args:
            roi: the region of interest W.
            components: m key-framed components.
            times_s: (M,) strictly increasing collocation times t_k [s].
            weights: (M, m) mixing proportions w_ik, each row in the simplex.

        Raises:
            ValueError: naming the offending argument.
        """
        times_s = np.array(times_s, dtype=float)
        weights = np.array(weights, dtype=float)
        if len(components) < 1:
            raise ValueError('components: need at least one component')
        if times_s.ndim != 1 or len(times_s) < 1 or not np.all(np.isfinite(times_s)):
            raise ValueError(f'times_s: expected M >= 1 finite times, got {times_s!r}')
        if np.any(np.diff(times_s) <= 0.0):
            raise ValueError('times_s: must be strictly increasing')
        if weights.shape != (len(times_s), len(components)):
            raise ValueError(f'weights: expected shape ({len(times_s)}, {len(components)}), '
                             f'got {weights.shape}')
        if not np.all(np.isfinite(weights)) or np.any(weights < 0.0):
            raise ValueError('weights: must be finite and >= 0')
        if np.any(np.abs(weights.sum(axis=1) - 1.0) > WEIGHT_SUM_TOLERANCE):
            raise ValueError('weights: every row must sum to 1')
        self.roi = roi
        self.components = tuple(components)
        self.times_s = times_s
        self.weights = weights / weights.sum(axis=1, keepdims=True)

    @property
    def component_count(self) -> int:
        """Number m of components."""
        return len(self.components)

    @property
    def collocation_count(self) -> int:
        """Number M of collocation times."""
        return len(self.times_s)

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> MixtureSchedule:
        """Build the schedule from the scenario's `mixture` section (weights default uniform).

        Raises:
            ScenarioError: naming the offending field.
        """
        section = scenario.settings.mixture
        count = section.collocation_count
        if not section.components:
            raise ScenarioError('mixture.components: expected a non-empty list')
        drifting = section.drift == 'current'
        components = [_parse_component(component, f'mixture.components[{index}]', scenario.roi,
                                       drifting=drifting)
                      for index, component in enumerate(section.components)]
        if drifting:
            ocean = ocean_from_scenario(scenario)
            components = [drift_component(component, ocean, end_s=scenario.time.end_s,
                                          step_s=section.drift_step_s, roi=scenario.roi,
                                          where=f'mixture.components[{index}]')
                          for index, component in enumerate(components)]
        weights = _parse_weights(section.weights, count=count, component_count=len(components))
        return cls(roi=scenario.roi, components=components,
                   times_s=collocation_times(scenario.time.start_s, scenario.time.end_s, count),
                   weights=weights)

    def with_weights(self, weights: np.ndarray) -> MixtureSchedule:
        """The same components and times with other (M, m) weights."""
        return MixtureSchedule(roi=self.roi, components=self.components, times_s=self.times_s,
                               weights=weights)

    def later_count(self, time_s: float) -> int:
        """Number of collocation times after time_s (the last ones)."""
        return self.collocation_count - int(np.searchsorted(self.times_s, time_s, side='right'))

    def after(self, time_s: float) -> MixtureSchedule:
        """The schedule of the collocation times after time_s only (there must be one)."""
        kept = self.collocation_count - self.later_count(time_s)
        return MixtureSchedule(roi=self.roi, components=self.components,
                               times_s=self.times_s[kept:], weights=self.weights[kept:])

    def with_later_weights(self, time_s: float, later_weights: np.ndarray) -> MixtureSchedule:
        """This schedule with new weights (later_count(time_s), m) at the collocation times after
        time_s, those at or before it kept bit for bit (a replan: normalizing a row
        once more can move it by an ulp, and the snapshots published from it must not change).
        """
        kept = self.collocation_count - self.later_count(time_s)
        schedule = self.with_weights(np.vstack([self.weights[:kept], later_weights]))
        schedule.weights[:kept] = self.weights[:kept]
        return schedule

    def components_at(self, time_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Component means (m, 2) [m] and covariances (m, 2, 2) [m^2] at time_s."""
        frames = [component.at(time_s) for component in self.components]
        return np.array([mean for mean, _ in frames]), np.array([cov for _, cov in frames])

    def weights_at(self, time_s: float) -> np.ndarray:
        """Weights (m,) at time_s: linear between collocation times, held outside [t_1, t_M]."""
        return np.array([np.interp(time_s, self.times_s, column) for column in self.weights.T])

    def snapshot(self, time_s: float, weights: np.ndarray) -> GaussianMixture:
        """The components at time_s with the given weights (m,)."""
        means, covariances = self.components_at(time_s)
        return GaussianMixture(means=means, covariances=covariances, weights=weights,
                               roi=self.roi)

    def at(self, time_s: float) -> GaussianMixture:
        """The interpolated snapshot f_x(., t) of eq. 9 at time_s."""
        if not math.isfinite(time_s):
            raise ValueError(f'time_s: must be finite, got {time_s!r}')
        return self.snapshot(time_s, self.weights_at(time_s))


def drift_component(component: ComponentKeyFrames, ocean: OceanField, *, end_s: float,
                    step_s: float, roi: Roi, where: str) -> ComponentKeyFrames:
    """The component carried by the current from its first key frame to end_s: key frames every
    step_s (and at end_s), the mean advected (core.ocean.field.advect), the covariance the
    component's own at that time; held before its first key frame and after end_s.

    Raises:
        ScenarioError: naming the component when the current carries its mean out of W.
    """
    start_s = float(component.times_s[0])
    times = np.append(np.arange(start_s, end_s, step_s), end_s) if end_s > start_s \
        else np.array([start_s])
    means = advect(ocean, component.means_m[:1], times)[:, 0]
    outside = np.flatnonzero(~roi.contains(means))
    if len(outside):
        index = int(outside[0])
        raise ScenarioError(f'{where}: the current carries its mean out of the ROI by t = '
                            f'{times[index]:g} s (to {np.round(means[index]).tolist()} m); '
                            'move its first key frame upstream or shorten the mission')
    covariances = np.array([component.at(time_s)[1] for time_s in times])
    return ComponentKeyFrames(times_s=times, means_m=means, covariances_m2=covariances)


def _parse_component(component: ComponentSettings, where: str, roi: Roi, *,
                     drifting: bool) -> ComponentKeyFrames:
    """Check one `mixture.components[i]`: key frames in time order, means in W, positive
    definite covariances, mass inside W; drifting: the frames after the first give covariances
    only (the current gives the mean, which those frames hold at the first one's until
    drift_component replaces it)."""
    if not component.key_frames:
        raise ScenarioError(f'{where}.key_frames: expected a non-empty list')
    times, means, covariances = [], [], []
    for index, frame in enumerate(component.key_frames):
        field = f'{where}.key_frames[{index}]'
        if drifting and index > 0:
            if frame.mean_m is not None:
                raise ScenarioError(f'{field}.mean_m: with mixture.drift: current the current '
                                    'moves the mean after the first key frame; give '
                                    'covariance_m2 alone')
            mean = means[0]
        elif frame.mean_m is None:
            raise ScenarioError(f'{field}.mean_m: missing')
        else:
            mean = np.array(frame.mean_m, dtype=float)
        if not roi.contains(mean):
            raise ScenarioError(f'{field}.mean_m: {mean.tolist()} lies outside the ROI '
                                f'[0, {roi.length_x_m:g}] x [0, {roi.length_y_m:g}]')
        covariance = np.array(frame.covariance_m2, dtype=float)
        try:
            check_covariances(covariance[np.newaxis], f'{field}.covariance_m2')
        except ValueError as error:
            raise ScenarioError(str(error).replace('covariance_m2[0]', 'covariance_m2')) from None
        if times and frame.time_s <= times[-1]:
            raise ScenarioError(f'{field}.time_s: key frames must be in increasing time order')
        times.append(frame.time_s)
        means.append(mean)
        covariances.append(covariance)
    keyed = ComponentKeyFrames(times_s=np.array(times), means_m=np.array(means),
                               covariances_m2=np.array(covariances))
    mass = rectangle_masses(keyed.means_m, keyed.covariances_m2, roi)
    if np.any(mass < MIN_COMPONENT_MASS):
        raise ScenarioError(f'{where}.key_frames[{int(np.argmin(mass))}]: component has no '
                            f'mass inside the ROI')
    return keyed


def _parse_weights(raw: Any, *, count: int, component_count: int) -> np.ndarray:
    """Validate optional `mixture.weights`: one row of m, or M rows; each normalized to sum 1."""
    if raw is None:
        return np.full((count, component_count), 1.0 / component_count)
    try:
        weights = np.array(raw, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f'mixture.weights: expected numbers, got {raw!r}') from None
    if weights.ndim == 1:
        weights = np.tile(weights, (count, 1))
    if weights.shape != (count, component_count):
        raise ScenarioError(f'mixture.weights: expected {component_count} weights or '
                            f'{count} rows of them, got shape {weights.shape}')
    if np.any(weights < 0.0):
        raise ScenarioError('mixture.weights: must be >= 0')
    sums = weights.sum(axis=1, keepdims=True)
    if np.any(sums <= 0.0):
        raise ScenarioError('mixture.weights: cannot normalize, a row sums to 0')
    return weights / sums
