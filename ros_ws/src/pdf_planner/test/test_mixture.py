"""Tests of the truncated, time-varying Gaussian mixture (eq. 9) and its scenario validation."""
from __future__ import annotations

import copy

import numpy as np
import pytest
from scipy import integrate
from scipy.stats import multivariate_normal

from pdf_planner.core.density.mixture import GaussianMixture, MixtureSchedule, rectangle_masses
from pdf_planner.core.ocean.field import advect
from pdf_planner.core.ocean.source import ocean_from_scenario
from pdf_planner.core.scenario import (Roi, ScenarioError, default_scenario_path, load_scenario,
                                       package_config_path, scenario_from_mapping)
from pdf_planner.core.simulation.validation import validate_mission

ROI = Roi(length_x_m=10.0, length_y_m=8.0)


def small_mixture(weights=(0.5, 0.3, 0.2)) -> GaussianMixture:
    return GaussianMixture(
        means=np.array([[1.0, 7.0], [5.0, 4.0], [9.5, 0.5]]),
        covariances=np.array([[[4.0, 3.6], [3.6, 4.0]], [[9.0, -2.0], [-2.0, 3.0]],
                              [[1.0, 0.2], [0.2, 0.5]]]),
        weights=np.array(weights), roi=ROI)


def test_rectangle_masses_match_numerical_integration():
    means = np.array([[1.0, 7.0], [0.0, 0.0], [10.0, 3.0], [5.0, 0.0]])
    covariances = np.array([[[4.0, 3.9], [3.9, 4.0]], [[1.0, 0.0], [0.0, 1.0]],
                            [[2.0, -1.3], [-1.3, 1.0]], [[25.0, -4.0], [-4.0, 1.0]]])
    masses = rectangle_masses(means, covariances, ROI)
    for mean, covariance, mass in zip(means, covariances, masses):
        density = multivariate_normal(mean, covariance).pdf
        expected, error = integrate.dblquad(lambda y, x: density([x, y]), 0.0, 10.0, 0.0, 8.0,
                                            epsabs=1e-11, epsrel=1e-11)
        assert mass == pytest.approx(expected, abs=1e-9)
    assert masses[1] == pytest.approx(0.25, abs=1e-12)


def test_density_normalized_over_roi_and_zero_outside():
    mixture = small_mixture()
    total, _ = integrate.dblquad(lambda y, x: float(mixture.density(np.array([x, y]))),
                                 0.0, 10.0, 0.0, 8.0, epsabs=1e-9)
    assert total == pytest.approx(1.0, abs=1e-6)
    outside = np.array([[-0.1, 4.0], [10.1, 4.0], [5.0, -1e-6], [5.0, 8.2]])
    assert np.all(mixture.density(outside) == 0.0)
    assert np.all(mixture.gradient(outside) == 0.0)


def test_grid_sums_to_one_and_has_shape_ny_nx():
    xs, ys, values = small_mixture().grid(200, 160)
    assert values.shape == (160, 200)
    assert xs[0] == pytest.approx(0.025) and ys[-1] == pytest.approx(8.0 - 0.025)
    assert values.sum() * (10.0 / 200) * (8.0 / 160) == pytest.approx(1.0, abs=2e-4)


def test_gradient_matches_finite_differences():
    mixture = small_mixture()
    points = np.array([[[2.0, 6.0], [5.5, 3.0]], [[9.0, 1.0], [0.3, 7.7]]])
    step = 1e-6
    numeric = np.stack([(mixture.density(points + [step, 0]) - mixture.density(points - [step, 0]))
                        / (2 * step),
                        (mixture.density(points + [0, step]) - mixture.density(points - [0, step]))
                        / (2 * step)], axis=-1)
    assert mixture.gradient(points).shape == (2, 2, 2)
    np.testing.assert_allclose(mixture.gradient(points), numeric, rtol=1e-6, atol=1e-12)
    density, gradient = mixture.density_and_gradient(points)
    np.testing.assert_allclose(density, mixture.density(points), rtol=1e-13)   # compiled
    np.testing.assert_array_equal(gradient, mixture.gradient(points))


def test_a_single_point_gets_the_density_and_gradient_of_many():
    mixture = small_mixture()
    points = np.random.default_rng(5).uniform([-1.0, -1.0], [11.0, 9.0], size=(300, 2))
    density, gradient = mixture.density_and_gradient(points)
    assert np.count_nonzero(density == 0.0) > 10 and np.count_nonzero(density) > 100
    for point, expected_density, expected_gradient in zip(points, density, gradient):
        single_density, single_gradient = mixture.density_and_gradient(point)
        assert single_density == pytest.approx(expected_density, rel=1e-12, abs=0.0)
        np.testing.assert_allclose(single_gradient, expected_gradient, rtol=1e-12, atol=1e-300)


def test_sampling_refuses_a_component_almost_outside_the_roi():
    far = GaussianMixture(means=np.array([[0.0, 0.0], [5.0, 4.0]]),
                          covariances=np.array([[[1e-2, 0.0], [0.0, 1e9]], np.eye(2)]),
                          weights=np.array([0.5, 0.5]), roi=ROI)
    assert far.masses[0] < 1e-4
    with pytest.raises(ValueError, match=r'covariances\[0\]: too little mass'):
        far.sample(100, np.random.default_rng(0))


def test_sampling_follows_the_truncated_density():
    mixture = small_mixture()
    samples = mixture.sample(40000, np.random.default_rng(3))
    assert np.all(ROI.contains(samples))
    left = np.mean(samples[:, 0] < 5.0)
    expected, _ = integrate.dblquad(lambda y, x: float(mixture.density(np.array([x, y]))),
                                    0.0, 5.0, 0.0, 8.0, epsabs=1e-9)
    assert left == pytest.approx(expected, abs=0.01)


@pytest.mark.parametrize('change, message', [
    ({'weights': [0.5, 0.6, 0.2]}, 'weights: must sum to 1'),
    ({'weights': [1.2, -0.2, 0.0]}, r'weights: each must be in \[0, 1\]'),
    ({'weights': [np.nan, 0.5, 0.5]}, 'weights: contains NaN'),
    ({'means': [[1.0, 7.0], [11.0, 4.0], [9.5, 0.5]]}, r'means\[1\].*outside the ROI'),
    ({'covariances': [[[4.0, 5.0], [5.0, 4.0]], [[9.0, 0], [0, 3.0]], [[1.0, 0], [0, 1.0]]]},
     r'covariances\[0\]: not positive definite'),
    ({'covariances': [[[4.0, 1.0], [0.0, 4.0]], [[9.0, 0], [0, 3.0]], [[1.0, 0], [0, 1.0]]]},
     r'covariances\[0\]: not symmetric'),
])
def test_snapshot_rejects_bad_input(change, message):
    arguments = {'means': [[1.0, 7.0], [5.0, 4.0], [9.5, 0.5]],
                 'covariances': [[[4.0, 0.0], [0.0, 4.0]]] * 3, 'weights': [0.5, 0.3, 0.2]}
    arguments.update(change)
    with pytest.raises(ValueError, match=message):
        GaussianMixture(means=np.array(arguments['means']),
                        covariances=np.array(arguments['covariances']),
                        weights=np.array(arguments['weights']), roi=ROI)


def paper_raw() -> dict:
    return copy.deepcopy(dict(load_scenario(default_scenario_path()).raw))


def test_schedule_interpolates_components_and_weights():
    raw = paper_raw()
    raw['mixture']['collocation_count'] = 4
    schedule = MixtureSchedule.from_scenario(scenario_from_mapping(raw))
    np.testing.assert_allclose(schedule.times_s, [8100.0, 16200.0, 24300.0, 32400.0])
    frames = raw['mixture']['components'][0]['key_frames']
    middle = schedule.at(16200.0)
    np.testing.assert_allclose(middle.means[0], 0.5 * (np.array(frames[0]['mean_m'])
                                                       + np.array(frames[1]['mean_m'])))
    np.testing.assert_allclose(middle.covariances[0], 0.5 * (
        np.array(frames[0]['covariance_m2']) + np.array(frames[1]['covariance_m2'])))
    changed = schedule.with_weights(np.eye(12)[:4])
    np.testing.assert_allclose(changed.weights_at(12150.0), 0.5 * (np.eye(12)[0] + np.eye(12)[1]))
    np.testing.assert_allclose(changed.weights_at(0.0), np.eye(12)[0])
    assert changed.at(12150.0).weights.sum() == pytest.approx(1.0)


def test_scenario_weights_are_normalized():
    raw = paper_raw()
    raw['mixture']['weights'] = [2.0] * 12
    schedule = MixtureSchedule.from_scenario(scenario_from_mapping(raw))
    np.testing.assert_allclose(schedule.weights, 1.0 / 12)


@pytest.mark.parametrize('edit, message', [
    (lambda m: m.update(weights=[0.0] * 12), 'mixture.weights: cannot normalize'),
    (lambda m: m.update(weights=[-1.0] + [1.0] * 11), r'mixture.weights: must be >= 0'),
    (lambda m: m.update(weights=[1.0] * 5), 'mixture.weights: expected 12 weights'),
    (lambda m: m.update(collocation_count=0), 'mixture.collocation_count: must be >= 1'),
    (lambda m: m['components'][2]['key_frames'][1].update(
        covariance_m2=[[1.0, 2.0], [2.0, 1.0]]),
     r'mixture.components\[2\].key_frames\[1\].covariance_m2: not positive definite'),
    (lambda m: m['components'][4]['key_frames'][0].update(mean_m=[-5.0, 100.0]),
     r'mixture.components\[4\].key_frames\[0\].mean_m: .* outside the ROI'),
    (lambda m: m['components'][1]['key_frames'][0].update(mean_m=[float('nan'), 1.0]),
     r'mixture.components\[1\].key_frames\[0\].mean_m: contains NaN'),
    (lambda m: m['components'][1]['key_frames'][1].update(time_s=0.0),
     r'mixture.components\[1\].key_frames\[1\].time_s: key frames must be in increasing'),
    (lambda m: m.update(components=[]), 'mixture.components: expected a non-empty list'),
])
def test_scenario_validation_names_the_field(edit, message):
    raw = paper_raw()
    edit(raw['mixture'])
    with pytest.raises(ScenarioError, match=message):
        MixtureSchedule.from_scenario(scenario_from_mapping(raw))


class UniformCurrent:
    """A current of one velocity everywhere and always."""

    def __init__(self, velocity_mps) -> None:
        self.velocity_mps = np.asarray(velocity_mps, dtype=float)

    def velocity(self, points, t):
        return np.tile(self.velocity_mps, (len(points), 1))


class Rotation:
    """Solid-body rotation about a centre, one turn in period_s."""

    def __init__(self, centre_m, period_s: float) -> None:
        self.centre_m = np.asarray(centre_m, dtype=float)
        self.rate = 2.0 * np.pi / period_s

    def velocity(self, points, t):
        offset = np.asarray(points) - self.centre_m
        return self.rate * np.column_stack([-offset[:, 1], offset[:, 0]])


def test_advection_carries_points_with_a_uniform_current_and_round_a_rotation():
    times = np.arange(0.0, 32401.0, 600.0)
    start = np.array([[10000.0, 20000.0], [50000.0, 40000.0]])
    path = advect(UniformCurrent([0.3, -0.2]), start, times)
    np.testing.assert_allclose(path, start + times[:, None, None] * [0.3, -0.2], atol=1e-6)
    centre = np.array([45000.0, 40000.0])
    turn = advect(Rotation(centre, period_s=32400.0), start, times)
    radii = np.hypot(*(turn - centre).transpose(2, 0, 1))
    np.testing.assert_allclose(radii, np.broadcast_to(radii[0], radii.shape), rtol=1e-5)
    np.testing.assert_allclose(turn[-1], start, atol=1e-4 * radii[0].max())
    np.testing.assert_allclose(turn[len(times) // 2], 2.0 * centre - start, atol=1.0)
    with pytest.raises(ValueError, match='strictly increasing'):
        advect(UniformCurrent([0.1, 0.0]), start, [0.0, 0.0])


def drifting_raw(**mixture) -> dict:
    raw = paper_raw()
    raw['mixture'].update(drift='current', **mixture)
    for component in raw['mixture']['components']:
        for frame in component['key_frames'][1:]:
            del frame['mean_m']
    return raw


def test_drifting_components_follow_the_scenario_current_and_keep_their_covariances():
    raw = drifting_raw()
    scenario = scenario_from_mapping(raw)
    schedule = MixtureSchedule.from_scenario(scenario)
    first = np.array([component['key_frames'][0]['mean_m']
                      for component in raw['mixture']['components']])
    fine = advect(ocean_from_scenario(scenario), first, np.arange(0.0, 32401.0, 60.0))
    for time_s in (1800.0, 9000.0, 32400.0):
        means, covariances = schedule.components_at(time_s)
        np.testing.assert_allclose(means, fine[int(time_s / 60.0)], atol=5.0)
        still = MixtureSchedule.from_scenario(scenario_from_mapping(paper_raw()))
        np.testing.assert_allclose(covariances, still.components_at(time_s)[1])
    drift_m = np.hypot(*(schedule.components_at(32400.0)[0] - first).T)
    assert np.all(drift_m > 3000.0)           # the shelf current carries them kilometres
    assert not np.allclose(schedule.components_at(32400.0)[0],
                           still.components_at(32400.0)[0], atol=1000.0)


@pytest.mark.parametrize(('edit', 'message'), [
    (lambda raw: raw['mixture'].update(drift='wind'), r"mixture\.drift: expected one of"),
    (lambda raw: raw['mixture'].update(drift_step_s=0.0),
     r'mixture\.drift_step_s: must be > 0'),
    (lambda raw: raw['mixture']['components'][2]['key_frames'][1].update(mean_m=[1.0, 2.0]),
     r'mixture\.components\[2\]\.key_frames\[1\]\.mean_m: with mixture\.drift: current'),
    (lambda raw: raw['mixture']['components'][0]['key_frames'][0].update(mean_m=[900.0, 900.0]),
     r'mixture\.components\[0\]: the current carries its mean out of the ROI by t = '),
])
def test_drift_refuses_what_it_cannot_use_by_field(edit, message):
    raw = drifting_raw()
    edit(raw)
    with pytest.raises(ScenarioError, match=message):
        MixtureSchedule.from_scenario(scenario_from_mapping(raw))


def test_the_drifting_search_scenario_is_valid_and_its_areas_drift_several_fov_radii():
    scenario = load_scenario(package_config_path('drifting_search.yaml'))
    validate_mission(scenario)
    schedule = MixtureSchedule.from_scenario(scenario)
    start, _ = schedule.components_at(scenario.time.start_s)
    end, covariances = schedule.components_at(scenario.time.end_s)
    radius = scenario.settings.fleet.fov_radius_m
    assert np.all(np.hypot(*(end - start).T) > 3.0 * radius)
    assert np.all(covariances[:, 0, 0] > schedule.components_at(0.0)[1][:, 0, 0])
