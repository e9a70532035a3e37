"""Cooperative track detection (paper eqs. 5-8): coverage factors by FFT, P_t, and Monte Carlo."""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
import scipy.fft
from scipy.special import comb, gammaln

from pdf_planner.core.geometry.polygons import segment_distances
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.scenario import Roi, Scenario, ScenarioError
from pdf_planner.core.scenario.settings import TrackDetectionSettings, choices_of

FORMULAS = choices_of(TrackDetectionSettings, 'formula')
"""binomial: exact Bernoulli trials; poisson: the paper's eq. 8, valid for n >> 1, phi << 1.
At the paper's n = 12 they differ (benchmarks/bench_mixture_optimizer.py compares both with
Monte Carlo; docs/performance.md)."""

KERNEL_SUBSAMPLES = 4
"""Sub-points per cell side used to compute the fraction of a cell inside a detection region."""


def detection_probability(phi: np.ndarray, *, sensor_count: int, required: int,
                          formula: str) -> np.ndarray:
    """Probability that at least k of n sensors fall in a detection region of coverage phi.

    binomial: 1 - sum_{m<k} C(n, m) phi^m (1 - phi)^(n - m) (exact for n i.i.d. sensors);
    poisson: 1 - exp(-n phi) sum_{m<k} (n phi)^m / m! (the integrand of eq. 8).
    """
    return detection_probability_and_derivative(phi, sensor_count=sensor_count,
                                                required=required, formula=formula)[0]


def detection_probability_and_derivative(phi: np.ndarray, *, sensor_count: int, required: int,
                                         formula: str) -> tuple[np.ndarray, np.ndarray]:
    """detection_probability and its derivative in phi, in closed form.

    binomial: d/dphi = n C(n-1, k-1) phi^(k-1) (1 - phi)^(n-k);
    poisson: d/dphi = n e^(-n phi) (n phi)^(k-1) / (k-1)!.
    """
    phi = np.clip(phi, 0.0, 1.0)
    if formula == 'binomial':
        if required > sensor_count:
            return np.zeros_like(phi), np.zeros_like(phi)
        miss = 1.0 - phi
        miss_power = _integer_power(miss, sensor_count - required)      # (1 - phi)^(n - k)
        derivative = (sensor_count * comb(sensor_count - 1, required - 1)
                      * _integer_power(phi, required - 1) * miss_power)
        miss_power = miss_power * miss                                   # m = k - 1 below
        total = np.zeros_like(phi)
        for count in range(required - 1, -1, -1):
            total += comb(sensor_count, count) * _integer_power(phi, count) * miss_power
            miss_power *= miss
        return 1.0 - total, derivative
    if formula == 'poisson':
        mean = sensor_count * phi
        term = np.exp(-mean)
        total = term.copy()
        for count in range(1, required):
            term = term * mean / count
            total += term
        derivative = sensor_count * np.exp(
            -mean + (required - 1) * np.log(np.maximum(mean, 1e-300)) - gammaln(required))
        return 1.0 - total, derivative
    raise ValueError(f'formula: expected one of {FORMULAS}, got {formula!r}')


def _integer_power(base: np.ndarray, exponent: int) -> np.ndarray:
    """base ** exponent for an integer exponent >= 0 by repeated squaring (faster than pow)."""
    result = np.ones_like(base)
    factor = base
    while exponent:
        if exponent & 1:
            result = result * factor
        exponent >>= 1
        if exponent:
            factor = factor * factor
    return result


@dataclass(frozen=True)
class TrackModel:
    """Target tracks of eq. 5: constant speed V ~ f_V and heading theta ~ f_theta over Delta T.

    f_V and f_theta are piecewise constant on equal bins; the FFT model uses the bin centres and
    the Monte Carlo check samples inside the bins, so both integrate the same distributions.
    """

    duration_s: float            # Delta T
    speed_min_mps: float         # V_min
    speed_max_mps: float         # V_max
    speed_weights: np.ndarray    # (S,) mass of f_V in each of S equal speed bins
    heading_weights: np.ndarray  # (H,) mass of f_theta in each of H bins centred on 2 pi h / H

    @classmethod
    def create(cls, *, duration_s: float, speed_min_mps: float, speed_max_mps: float,
               speed_samples: int, heading_samples: int,
               heading_weights: Sequence[float] | None = None) -> TrackModel:
        """Uniform f_V on [V_min, V_max]; f_theta uniform unless heading_weights (H,) is given.

        Raises:
            ValueError: naming the offending argument.
        """
        if not duration_s > 0.0:
            raise ValueError(f'duration_s: must be > 0, got {duration_s}')
        if not 0.0 <= speed_min_mps <= speed_max_mps:
            raise ValueError(f'speed range: need 0 <= V_min <= V_max, got '
                             f'[{speed_min_mps}, {speed_max_mps}]')
        if speed_samples < 1 or heading_samples < 1:
            raise ValueError('speed_samples and heading_samples: must be >= 1')
        if heading_weights is None:
            headings = np.full(heading_samples, 1.0 / heading_samples)
        else:
            headings = np.array(heading_weights, dtype=float)
            if headings.shape != (heading_samples,):
                raise ValueError(f'heading_weights: expected {heading_samples} values, '
                                 f'got shape {headings.shape}')
            if not np.all(np.isfinite(headings)) or np.any(headings < 0.0) or headings.sum() <= 0:
                raise ValueError('heading_weights: must be finite, >= 0 and not all 0')
            headings = headings / headings.sum()
        return cls(duration_s=float(duration_s), speed_min_mps=float(speed_min_mps),
                   speed_max_mps=float(speed_max_mps),
                   speed_weights=np.full(speed_samples, 1.0 / speed_samples),
                   heading_weights=headings)

    @property
    def headings_rad(self) -> np.ndarray:
        """(H,) bin-centre headings theta_h = 2 pi h / H [rad]."""
        return 2.0 * math.pi * np.arange(len(self.heading_weights)) / len(self.heading_weights)

    @property
    def speeds_mps(self) -> np.ndarray:
        """(S,) bin-centre speeds [m/s]."""
        count = len(self.speed_weights)
        return self.speed_min_mps + (np.arange(count) + 0.5) * (
            self.speed_max_mps - self.speed_min_mps) / count

    def kernels(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All (theta, V) pairs, heading-major: headings (J,), speeds (J,), weights (J,)."""
        headings, speeds = np.meshgrid(self.headings_rad, self.speeds_mps, indexing='ij')
        weights = np.outer(self.heading_weights, self.speed_weights)
        return headings.ravel(), speeds.ravel(), weights.ravel()

    def sample(self, count: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Draw count headings [rad] and speeds [m/s] from the piecewise-constant f_theta, f_V."""
        heading_count = len(self.heading_weights)
        bins = rng.choice(heading_count, size=count, p=self.heading_weights)
        headings = 2.0 * math.pi * (bins + rng.uniform(-0.5, 0.5, count)) / heading_count
        speed_count = len(self.speed_weights)
        speed_bins = rng.choice(speed_count, size=count, p=self.speed_weights)
        speeds = self.speed_min_mps + (speed_bins + rng.uniform(0.0, 1.0, count)) * (
            self.speed_max_mps - self.speed_min_mps) / speed_count
        return headings, speeds


def _fft_length(minimum: int, stride: int) -> int:
    """Smallest fast FFT length >= minimum that the stride divides."""
    length = scipy.fft.next_fast_len(minimum)
    while length % stride:
        length = scipy.fft.next_fast_len(length + 1)
    return length


class CoverageModel:
    """Coverage factors phi (eq. 7) and track-detection probability P_t (eq. 8) on a grid of W.

    phi(x_T0, V, theta) is the f_x-mass of the detection region, the track segment of eq. 5
    grown by r. On the grid it is a correlation phi[a] = sum_d f[a + d] K[d] dA of the density
    with the stadium kernel K of each (theta, V), computed for every start point at once by
    zero-padded FFTs (no wrap-around); the density is 0 outside W, so tracks leaving W count
    only the part of their detection region inside W. Start points are every `start_stride`-th
    cell centre; only those outputs are formed (the spectrum is folded before the inverse FFT).
    phi is linear in the weights, so it is kept per component and P_t and its gradient in the
    weights are cheap.
    """

    def __init__(self, *, roi: Roi, track: TrackModel, radius_m: float, sensor_count: int,
                 required_detections: int, grid_cells: tuple[int, int] = (128, 128),
                 start_stride: int = 4, formula: str = 'binomial',
                 target_density: Callable[[np.ndarray], np.ndarray] | None = None,
                 workers: int = 1) -> None:
        """Precompute the kernels' spectra.

        Args:
            roi: the region of interest W.
            track: the target track distributions f_V, f_theta and Delta T.
            radius_m: sensor range r [m].
            sensor_count: n.
            required_detections: k, detections by distinct sensors that declare a track.
            grid_cells: (nx, ny) cells over W for the density.
            start_stride: target start points every start_stride cells in x and y.
            formula: 'binomial' (exact) or 'poisson' (eq. 8).
            target_density: f_T(points (..., 2)) of the start points; uniform on W if None.
            workers: threads for the FFTs (1: faster when other nodes share the cores).

        Raises:
            ValueError: naming the offending argument.
        """
        check_coverage_settings(radius_m=radius_m, sensor_count=sensor_count,
                                required_detections=required_detections, grid_cells=grid_cells,
                                start_stride=start_stride, formula=formula)
        nx, ny = (int(value) for value in grid_cells)
        self.roi = roi
        self.track = track
        self.radius_m = float(radius_m)
        self.sensor_count = int(sensor_count)
        self.required_detections = int(required_detections)
        self.formula = formula
        self.grid_cells = (nx, ny)
        self.stride = int(start_stride)
        self.workers = workers
        self.cell_m = (roi.length_x_m / nx, roi.length_y_m / ny)
        self.offset = (self.stride - 1) // 2
        starts_x = np.arange(self.offset, nx, self.stride)
        starts_y = np.arange(self.offset, ny, self.stride)
        self.start_shape = (len(starts_y), len(starts_x))
        centres_x = (starts_x + 0.5) * self.cell_m[0]
        centres_y = (starts_y + 0.5) * self.cell_m[1]
        self.start_points = np.stack(np.meshgrid(centres_x, centres_y), axis=-1).reshape(-1, 2)
        if target_density is None:
            start_weights = np.ones(len(self.start_points))
        else:
            start_weights = np.asarray(target_density(self.start_points), dtype=float)
            if start_weights.shape != (len(self.start_points),) or not np.all(
                    np.isfinite(start_weights)) or np.any(start_weights < 0.0) or \
                    start_weights.sum() <= 0.0:
                raise ValueError('target_density: must give finite values >= 0, not all 0')
        self.start_weights = start_weights / start_weights.sum()
        headings, speeds, self.kernel_weights = track.kernels()
        self._measure = np.outer(self.kernel_weights, self.start_weights).ravel()
        self.kernel_headings_rad = headings
        self.kernel_speeds_mps = speeds
        reach_m = float(np.max(speeds)) * track.duration_s + self.radius_m
        self.reach_cells = (int(math.ceil(reach_m / self.cell_m[0])) + 1,
                            int(math.ceil(reach_m / self.cell_m[1])) + 1)
        self.fft_shape = (_fft_length(ny + self.reach_cells[1], self.stride),
                          _fft_length(nx + self.reach_cells[0], self.stride))
        spectra = np.conj(scipy.fft.rfft2(self._kernel_grids().astype(np.float32),
                                          workers=workers))
        rows = self.fft_shape[0] // self.stride
        self._kernel_spectra = np.ascontiguousarray(   # (py/s, px/2+1, J, s) for the fold
            spectra.reshape(len(spectra), self.stride, rows, -1).transpose(2, 3, 0, 1))

    @classmethod
    def from_scenario(cls, scenario: Scenario, **overrides: Any) -> CoverageModel:
        """Build from the scenario's `track_detection` and `fleet` sections; overrides win.

        Raises:
            ScenarioError: naming the offending field.
        """
        track, settings = parse_track_detection(scenario)
        settings.update(overrides)
        try:
            return cls(roi=scenario.roi, track=track, **settings)
        except ValueError as error:
            raise ScenarioError(f'track_detection: {error}') from None

    def with_sensor_count(self, sensor_count: int) -> CoverageModel:
        """The same model for a fleet of another size n, e.g. after AUVs were lost (a
        replan). The kernels are shared: phi (eq. 7) does not depend on n, only P_t (eq. 8)
        does, so component_phi arrays computed with this model serve the other too.

        Raises:
            ValueError: if sensor_count < 1.
        """
        if sensor_count < 1:
            raise ValueError(f'sensor_count: must be >= 1, got {sensor_count}')
        model = copy.copy(self)
        model.sensor_count = int(sensor_count)
        return model

    def _kernel_grids(self) -> np.ndarray:
        """Stadium kernels K[d] (J, Py, Px): the fraction of offset cell d in the detection region.

        Offsets are stored with wrap-around (negative offsets at the far end), as the FFT
        correlation needs. The distance to a track segment [0, L u] is sqrt(perp^2 + excess^2),
        with excess how far the point's projection on u lies outside [0, L].
        """
        reach_x, reach_y = self.reach_cells
        offsets_x = np.arange(-reach_x, reach_x + 1)
        offsets_y = np.arange(-reach_y, reach_y + 1)
        sub = (np.arange(KERNEL_SUBSAMPLES) + 0.5) / KERNEL_SUBSAMPLES - 0.5
        xs = (offsets_x[:, np.newaxis] + sub).ravel() * self.cell_m[0]
        ys = (offsets_y[:, np.newaxis] + sub).ravel() * self.cell_m[1]
        grid_x, grid_y = np.meshgrid(xs, ys)
        grids = np.zeros((len(self.kernel_weights),) + self.fft_shape)
        rows = offsets_y % self.fft_shape[0]
        cols = offsets_x % self.fft_shape[1]
        radius2 = self.radius_m ** 2
        cache: dict[float, tuple[np.ndarray, np.ndarray]] = {}
        for index, (heading, speed) in enumerate(zip(self.kernel_headings_rad,
                                                     self.kernel_speeds_mps)):
            if heading not in cache:
                along = grid_x * math.cos(heading) + grid_y * math.sin(heading)
                perp2 = (grid_x * math.sin(heading) - grid_y * math.cos(heading)) ** 2
                cache = {heading: (along, perp2)}
            along, perp2 = cache[heading]
            length = speed * self.track.duration_s
            excess = along - np.clip(along, 0.0, length)
            inside = perp2 + excess * excess <= radius2
            fraction = inside.reshape(len(offsets_y), KERNEL_SUBSAMPLES, len(offsets_x),
                                      KERNEL_SUBSAMPLES).mean(axis=(1, 3))
            grids[index][np.ix_(rows, cols)] = fraction
        return grids

    def density_grids(self, mixture: GaussianMixture) -> np.ndarray:
        """W-normalized component densities f_i at the cell centres, (m, ny, nx) [1/m^2]."""
        _, _, points = mixture.grid_points(*self.grid_cells)
        return mixture.component_densities(points)

    def correlate(self, grids: np.ndarray) -> np.ndarray:
        """Coverage factors of gridded densities (c, ny, nx): (c, J, start count).

        phi[a] = dA sum_d f[a + d] K[d] at the start cells a, by zero-padded FFTs: the grids are
        shifted so that the first start cell is index 0 and transformed; the products with
        conj(K^) (correlation), folded along y onto the start rows, are one small batched
        matrix product per folded frequency; the inverse transforms are formed at the start rows
        and columns only. Single precision: phi is accurate to about 1e-6 of its largest value.
        """
        grids = np.asarray(grids, dtype=float)
        py, px = self.fft_shape
        ny_start, nx_start = self.start_shape
        padded = np.zeros((len(grids), py, px), dtype=np.float32)
        padded[:, :grids.shape[1], :grids.shape[2]] = grids
        padded = np.roll(padded, (-self.offset, -self.offset), axis=(1, 2))
        spectra = scipy.fft.rfft2(padded, workers=self.workers)
        folded_rows = py // self.stride
        spectra = spectra.reshape(len(grids), self.stride, folded_rows, -1).transpose(2, 3, 1, 0)
        folded = np.matmul(self._kernel_spectra, spectra)      # (py/s, px/2+1, J, c)
        rows = scipy.fft.ifft(folded, axis=0, overwrite_x=True, workers=self.workers)
        rows = np.ascontiguousarray(rows[:ny_start].transpose(3, 2, 0, 1))  # (c, J, ny_s, .)
        values = scipy.fft.irfft(rows, n=px, axis=3, workers=self.workers)
        values = values[..., :self.stride * nx_start:self.stride]
        result = values.reshape(len(grids), len(self.kernel_weights), -1).astype(float)
        result *= self.cell_m[0] * self.cell_m[1] / self.stride
        return result

    def component_phi(self, mixture: GaussianMixture) -> np.ndarray:
        """Coverage factor of each component, phi_i (m, J, start count); phi = sum_i w_i phi_i."""
        return self.correlate(self.density_grids(mixture))

    def probability(self, component_phi: np.ndarray, weights: np.ndarray, *,
                    formula: str | None = None) -> float:
        """P_t (eq. 8) for the weights (m,) of precomputed component coverage factors (m, J, A)."""
        table = component_phi.reshape(len(weights), -1)
        phi = np.einsum('i,ij->j', np.asarray(weights, dtype=float), table)
        detected = detection_probability(phi, sensor_count=self.sensor_count,
                                         required=self.required_detections,
                                         formula=formula or self.formula)
        return float(np.einsum('i,i->', self._measure, detected))

    def probability_and_gradient(self, component_phi: np.ndarray, weights: np.ndarray
                                 ) -> tuple[float, np.ndarray]:
        """P_t and its analytic gradient dP_t / dw_i (m,) (phi is linear in w).

        Sums by einsum rather than BLAS, whose threads stall when other processes share the
        cores (the optimizer runs beside the mission's other nodes).
        """
        table = component_phi.reshape(len(weights), -1)
        phi = np.einsum('i,ij->j', np.asarray(weights, dtype=float), table)
        detected, derivative = detection_probability_and_derivative(
            phi, sensor_count=self.sensor_count, required=self.required_detections,
            formula=self.formula)
        derivative *= self._measure
        return (float(np.einsum('i,i->', self._measure, detected)),
                np.einsum('ij,j->i', table, derivative))

    def track_detection_probability(self, mixture: GaussianMixture, *,
                                    formula: str | None = None) -> float:
        """P_t (eq. 8) of one mixture snapshot."""
        return self.probability(self.component_phi(mixture), mixture.weights, formula=formula)


def check_coverage_settings(*, radius_m: float, sensor_count: int, required_detections: int,
                            grid_cells: tuple[int, int], start_stride: int,
                            formula: str) -> None:
    """Refuse CoverageModel settings that cannot work (cheap: no kernel is built).

    Raises:
        ValueError: naming the offending argument.
    """
    if not radius_m > 0.0 or not math.isfinite(radius_m):
        raise ValueError(f'radius_m: must be > 0, got {radius_m}')
    if sensor_count < 1:
        raise ValueError(f'sensor_count: must be >= 1, got {sensor_count}')
    if required_detections < 1:
        raise ValueError(f'required_detections: must be >= 1, got {required_detections}')
    nx, ny = (int(value) for value in grid_cells)
    if nx < 2 or ny < 2:
        raise ValueError(f'grid_cells: need at least 2 x 2 cells, got {grid_cells}')
    if not 1 <= start_stride <= min(nx, ny):
        raise ValueError(f'start_stride: must be in [1, {min(nx, ny)}], got {start_stride}')
    if formula not in FORMULAS:
        raise ValueError(f'formula: expected one of {FORMULAS}, got {formula!r}')


def parse_track_detection(scenario: Scenario) -> tuple[TrackModel, dict[str, Any]]:
    """The track model and CoverageModel keyword settings of a scenario, fully validated.

    Cheap (no FFT kernel is built): the mission runner validates the section with it before any
    node starts; CoverageModel.from_scenario builds on it.

    Raises:
        ScenarioError: naming the offending field of `track_detection` or `fleet`.
    """
    section = scenario.settings.track_detection
    fleet = scenario.settings.fleet
    track = TrackModel.create(
        duration_s=section.track_duration_s, speed_min_mps=section.target_speed_min_mps,
        speed_max_mps=section.target_speed_max_mps, speed_samples=section.speed_samples,
        heading_samples=section.heading_samples,
        heading_weights=_heading_weights(section.heading_distribution,
                                         section.heading_samples))
    settings: dict[str, Any] = {
        'radius_m': fleet.fov_radius_m, 'sensor_count': fleet.count,
        'required_detections': section.required_detections,
        'grid_cells': section.grid_cells, 'start_stride': section.start_stride,
        'formula': section.formula,
    }
    try:
        check_coverage_settings(**settings)
    except ValueError as error:
        raise ScenarioError(f'track_detection: {error}') from None
    return track, settings


def _heading_weights(distribution: str | tuple[float, ...], count: int) -> np.ndarray | None:
    """`track_detection.heading_distribution`: 'uniform' (None) or count weights."""
    field = 'track_detection.heading_distribution'
    if distribution == 'uniform':
        return None
    if len(distribution) != count:
        raise ScenarioError(f"{field}: expected 'uniform' or a list of {count} weights, "
                            f'got {list(distribution)!r}')
    weights = np.array(distribution, dtype=float)
    if weights.sum() <= 0.0:
        raise ScenarioError(f'{field}: weights cannot normalize, they sum to 0')
    return weights


def monte_carlo_track_detection(mixture: GaussianMixture, *, track: TrackModel,
                                radius_m: float, sensor_count: int, required_detections: int,
                                trials: int, rng: np.random.Generator,
                                target_density_max: float | None = None,
                                target_density: Callable[[np.ndarray], np.ndarray] | None = None
                                ) -> tuple[float, float]:
    """Independent check of P_t: simulate n sensors and one target track per trial.

    Each trial draws n sensor positions from f_x, a start point from f_T (uniform on W, or by
    rejection under target_density_max), a heading and a speed, and counts the track as detected
    when at least k distinct sensors lie within r of the track segment of eq. 5.

    Returns:
        The estimate of P_t and its standard error.
    """
    sensors = mixture.sample(trials * sensor_count, rng).reshape(trials, sensor_count, 2)
    starts = _sample_starts(mixture.roi, trials, rng, target_density, target_density_max)
    headings, speeds = track.sample(trials, rng)
    lengths = speeds * track.duration_s
    ends = starts + lengths[:, np.newaxis] * np.stack([np.cos(headings), np.sin(headings)], -1)
    distances = segment_distances(sensors, starts[:, np.newaxis], ends[:, np.newaxis])
    detected = np.count_nonzero(distances <= radius_m, axis=1) >= required_detections
    estimate = float(np.mean(detected))
    return estimate, math.sqrt(max(estimate * (1.0 - estimate), 1e-12) / trials)


def _sample_starts(roi: Roi, count: int, rng: np.random.Generator,
                   density: Callable[[np.ndarray], np.ndarray] | None,
                   density_max: float | None) -> np.ndarray:
    """Target start points from f_T: uniform on W, or by rejection under density_max."""
    size = np.array([roi.length_x_m, roi.length_y_m])
    if density is None:
        return rng.uniform(0.0, 1.0, (count, 2)) * size
    if density_max is None or not density_max > 0.0:
        raise ValueError('target_density_max: needed (> 0) with a target_density')
    points = np.empty((count, 2))
    filled = 0
    while filled < count:
        draws = rng.uniform(0.0, 1.0, (2 * (count - filled), 2)) * size
        keep = rng.uniform(0.0, density_max, len(draws)) < density(draws)
        kept = draws[keep][:count - filled]
        points[filled:filled + len(kept)] = kept
        filled += len(kept)
    return points
