"""Tests of the coverage factor phi (eq. 7) by FFT correlation, P_t (eq. 8) and the Monte Carlo."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pdf_planner.core.detection.coverage import (CoverageModel, TrackModel, detection_probability,
                                                 detection_probability_and_derivative,
                                                 monte_carlo_track_detection, segment_distances)
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.scenario import Roi

ROI = Roi(length_x_m=20000.0, length_y_m=16000.0)


def mixture(weights=(0.5, 0.3, 0.2)) -> GaussianMixture:
    return GaussianMixture(
        means=np.array([[4000.0, 12000.0], [12000.0, 7000.0], [17000.0, 2500.0]]),
        covariances=np.array([[[6e6, 2e6], [2e6, 5e6]], [[1.2e7, -3e6], [-3e6, 6e6]],
                              [[3e6, 5e5], [5e5, 2e6]]]),
        weights=np.array(weights), roi=ROI)


def model(*, heading_weights=None, stride=2, cells=(40, 32), sensors=12, required=3,
          radius_m=1500.0, formula='binomial') -> CoverageModel:
    track = TrackModel.create(duration_s=1000.0, speed_min_mps=1.0, speed_max_mps=3.0,
                              speed_samples=2, heading_samples=8, heading_weights=heading_weights)
    return CoverageModel(roi=ROI, track=track, radius_m=radius_m, sensor_count=sensors,
                         required_detections=required, grid_cells=cells, start_stride=stride,
                         formula=formula)


def direct_discrete_phi(coverage: CoverageModel, grids: np.ndarray, kernel: int,
                        start: int) -> float:
    """The same discretization summed directly: fraction of every cell in the stadium."""
    nx, ny = coverage.grid_cells
    hx, hy = coverage.cell_m
    xs = (np.arange(nx * 4) + 0.5) * hx / 4
    ys = (np.arange(ny * 4) + 0.5) * hy / 4
    points = np.stack(np.meshgrid(xs, ys), axis=-1)
    origin = coverage.start_points[start]
    heading = coverage.kernel_headings_rad[kernel]
    length = coverage.kernel_speeds_mps[kernel] * coverage.track.duration_s
    end = origin + length * np.array([math.cos(heading), math.sin(heading)])
    inside = segment_distances(points, origin, end) <= coverage.radius_m
    fraction = inside.reshape(ny, 4, nx, 4).mean(axis=(1, 3))
    return float(np.sum(grids * fraction) * hx * hy)


def fine_phi(snapshot: GaussianMixture, origin, end, radius_m, cells=800) -> float:
    """Reference integral of f_x over the detection region (inside W) on a fine grid."""
    xs, ys, points = snapshot.grid_points(cells, cells)
    inside = segment_distances(points, np.asarray(origin), np.asarray(end)) <= radius_m
    area = (ROI.length_x_m / cells) * (ROI.length_y_m / cells)
    return float(np.sum(snapshot.density(points) * inside) * area)


@pytest.mark.parametrize('stride', [1, 2, 3])
def test_fft_phi_equals_direct_sum_of_the_same_discretization(stride):
    coverage = model(stride=stride)
    snapshot = mixture()
    grids = coverage.density_grids(snapshot)
    phi = coverage.component_phi(snapshot)
    assert phi.shape == (3, 16, len(coverage.start_points))
    rng = np.random.default_rng(1)
    for _ in range(12):
        kernel = int(rng.integers(16))
        start = int(rng.integers(len(coverage.start_points)))
        for component in range(3):
            expected = direct_discrete_phi(coverage, grids[component], kernel, start)
            assert phi[component, kernel, start] == pytest.approx(expected, abs=2e-7)


def test_fft_phi_matches_fine_numerical_integration():
    coverage = model(cells=(80, 64), stride=4)
    snapshot = mixture()
    phi = np.tensordot(snapshot.weights, coverage.component_phi(snapshot), axes=1)
    for kernel, place in [(0, [4000.0, 11000.0]), (5, [11000.0, 7000.0]),
                          (11, [16000.0, 3000.0]), (14, [6000.0, 9000.0])]:
        start = int(np.argmin(np.linalg.norm(coverage.start_points - place, axis=1)))
        origin = coverage.start_points[start]
        heading = coverage.kernel_headings_rad[kernel]
        length = coverage.kernel_speeds_mps[kernel] * coverage.track.duration_s
        end = origin + length * np.array([math.cos(heading), math.sin(heading)])
        expected = fine_phi(snapshot, origin, end, coverage.radius_m)
        assert expected > 1e-3
        assert phi[kernel, start] == pytest.approx(expected, rel=0.02)


def test_correlation_not_convolution_with_a_non_uniform_heading():
    """All targets head east (theta = 0): phi must integrate the region east of each start."""
    east_only = [1.0] + [0.0] * 7
    coverage = model(heading_weights=east_only, stride=1)
    snapshot = mixture()
    phi = np.tensordot(snapshot.weights, coverage.component_phi(snapshot), axes=1)
    start = int(np.argmin(np.linalg.norm(coverage.start_points - [9000.0, 7000.0], axis=1)))
    origin = coverage.start_points[start]
    west_model = model(heading_weights=[0.0] * 4 + [1.0] + [0.0] * 3, stride=1)
    west_phi = np.tensordot(snapshot.weights, west_model.component_phi(snapshot), axes=1)
    for kernel in (0, 1):  # theta = 0 (and pi for west_model's kernels 8, 9) at both speeds
        length = coverage.kernel_speeds_mps[kernel] * coverage.track.duration_s
        east = fine_phi(snapshot, origin, origin + [length, 0.0], coverage.radius_m)
        west = fine_phi(snapshot, origin, origin - [length, 0.0], coverage.radius_m)
        assert abs(east - west) > 0.2 * east          # the two differ here
        assert phi[kernel, start] == pytest.approx(east, rel=0.03)
        assert west_phi[kernel + 8, start] == pytest.approx(west, rel=0.03)


def test_no_wrap_around_and_tracks_leaving_the_roi():
    """A track heading east off the east edge sees nothing of mass packed at the west edge."""
    west_edge = GaussianMixture(means=np.array([[300.0, 8000.0]]),
                                covariances=np.array([[[4e5, 0.0], [0.0, 4e6]]]),
                                weights=np.array([1.0]), roi=ROI)
    coverage = model(heading_weights=[1.0] + [0.0] * 7, stride=1)
    phi = coverage.component_phi(west_edge)[0]
    start = int(np.argmin(np.linalg.norm(coverage.start_points - [19750.0, 8000.0], axis=1)))
    assert np.max(np.abs(phi[:2, start])) < 1e-6
    near = int(np.argmin(np.linalg.norm(coverage.start_points - [500.0, 8000.0], axis=1)))
    origin = coverage.start_points[near]
    length = coverage.kernel_speeds_mps[0] * coverage.track.duration_s
    expected = fine_phi(west_edge, origin, origin + [length, 0.0], coverage.radius_m)
    assert phi[0, near] == pytest.approx(expected, rel=0.03)


@pytest.mark.parametrize('formula', ['binomial', 'poisson'])
@pytest.mark.parametrize('sensors, required', [(12, 3), (5, 1), (20, 6), (2, 3)])
def test_detection_probability_derivative(formula, sensors, required):
    phi = np.linspace(0.001, 0.6, 50)
    options = {'sensor_count': sensors, 'required': required, 'formula': formula}
    value, derivative = detection_probability_and_derivative(phi, **options)
    step = 1e-7
    numeric = (detection_probability(phi + step, **options)
               - detection_probability(phi - step, **options)) / (2 * step)
    # atol: 1 - sum loses ~1e-16 absolute, so the finite differences are noisy where P ~ 0
    np.testing.assert_allclose(derivative, numeric, rtol=1e-5, atol=1e-7)
    assert np.all((value >= 0.0) & (value <= 1.0))


def test_binomial_definition_and_poisson_limit():
    phi = np.array([0.01, 0.1, 0.3])
    exact = detection_probability(phi, sensor_count=12, required=3, formula='binomial')
    by_hand = 1.0 - sum(math.comb(12, m) * phi ** m * (1 - phi) ** (12 - m) for m in range(3))
    np.testing.assert_allclose(exact, by_hand, rtol=1e-12)
    small = np.array([1e-4, 1e-3, 3e-3])
    many = detection_probability(small, sensor_count=2000, required=3, formula='binomial')
    paper = detection_probability(small, sensor_count=2000, required=3, formula='poisson')
    np.testing.assert_allclose(paper, many, rtol=5e-3)
    few = detection_probability(phi, sensor_count=12, required=3, formula='poisson')
    assert np.all(np.abs(few - exact) > 0.05 * exact)  # eq. 8 is off by 7-28 % at n = 12


def test_probability_gradient_matches_finite_differences():
    coverage = model()
    snapshot = mixture()
    phi = coverage.component_phi(snapshot)
    weights = np.array([0.2, 0.5, 0.3])
    value, gradient = coverage.probability_and_gradient(phi, weights)
    assert value == pytest.approx(coverage.probability(phi, weights), rel=1e-12)
    step = 1e-6
    numeric = np.array([(coverage.probability(phi, weights + step * e)
                         - coverage.probability(phi, weights - step * e)) / (2 * step)
                        for e in np.eye(3)])
    np.testing.assert_allclose(gradient, numeric, rtol=1e-6)


def test_fft_binomial_agrees_with_monte_carlo_at_n_12():
    coverage = model(cells=(80, 64), stride=2, radius_m=2500.0)
    snapshot = mixture()
    predicted = coverage.track_detection_probability(snapshot)
    estimate, error = monte_carlo_track_detection(
        snapshot, track=coverage.track, radius_m=2500.0, sensor_count=12, required_detections=3,
        trials=40000, rng=np.random.default_rng(5))
    assert predicted > 0.05
    assert abs(predicted - estimate) < 4.0 * error + 0.02 * predicted


def test_poisson_form_agrees_with_monte_carlo_for_many_sensors_and_small_phi():
    coverage = model(cells=(80, 64), stride=2, radius_m=300.0, sensors=400, required=3,
                     formula='poisson')
    snapshot = mixture()
    phi = np.tensordot(snapshot.weights, coverage.component_phi(snapshot), axes=1)
    assert phi.max() < 0.05
    predicted = coverage.track_detection_probability(snapshot)
    estimate, error = monte_carlo_track_detection(
        snapshot, track=coverage.track, radius_m=300.0, sensor_count=400, required_detections=3,
        trials=6000, rng=np.random.default_rng(8))
    assert abs(predicted - estimate) < 4.0 * error + 0.03 * predicted


def test_given_target_density_weights_the_start_points():
    def east_half(points):
        return (points[..., 0] > 10000.0).astype(float)

    track = TrackModel.create(duration_s=1000.0, speed_min_mps=1.0, speed_max_mps=3.0,
                              speed_samples=2, heading_samples=8)
    coverage = CoverageModel(roi=ROI, track=track, radius_m=2500.0, sensor_count=12,
                             required_detections=3, grid_cells=(80, 64), start_stride=2,
                             target_density=east_half)
    snapshot = mixture()
    predicted = coverage.track_detection_probability(snapshot)
    assert predicted != pytest.approx(model(cells=(80, 64), radius_m=2500.0)
                                      .track_detection_probability(snapshot), rel=0.05)
    estimate, error = monte_carlo_track_detection(
        snapshot, track=track, radius_m=2500.0, sensor_count=12, required_detections=3,
        trials=30000, rng=np.random.default_rng(2), target_density=east_half,
        target_density_max=1.0)
    assert abs(predicted - estimate) < 4.0 * error + 0.02 * predicted


@pytest.mark.parametrize('arguments, message', [
    ({'radius_m': 0.0}, 'radius_m: must be > 0'),
    ({'sensor_count': 0}, 'sensor_count: must be >= 1'),
    ({'required_detections': 0}, 'required_detections: must be >= 1'),
    ({'grid_cells': (1, 10)}, 'grid_cells: need at least 2 x 2'),
    ({'start_stride': 0}, r'start_stride: must be in \[1'),
    ({'formula': 'gauss'}, 'formula: expected one of'),
])
def test_coverage_model_rejects_bad_arguments(arguments, message):
    settings = {'roi': ROI, 'radius_m': 1000.0, 'sensor_count': 12, 'required_detections': 3,
                'track': TrackModel.create(duration_s=100.0, speed_min_mps=1.0,
                                           speed_max_mps=2.0, speed_samples=1,
                                           heading_samples=4)}
    settings.update(arguments)
    with pytest.raises(ValueError, match=message):
        CoverageModel(**settings)
