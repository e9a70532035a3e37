"""Tests of the multi-start SLSQP solve of NLP 10-12 and of the optimizer's scenario section."""
from __future__ import annotations

import copy
import itertools

import numpy as np
import pytest

from pdf_planner.core.detection.coverage import CoverageModel
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.detection.coupling import coupled_weights
from pdf_planner.core.detection.optimizer import optimize_schedule
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings
from pdf_planner.core.detection.results import cache_key, load_result, save_result
from pdf_planner.core.detection.slsqp import project_to_bounds_simplex, starting_points
from pdf_planner.core.scenario import (ScenarioError, default_scenario_path, load_scenario,
                                       scenario_from_mapping)


def small_raw(*, components=4, collocations=3, change=None, sensors=12) -> dict:
    """The paper's scenario cut down: fewer components, a coarse grid, few kernels."""
    raw = copy.deepcopy(dict(load_scenario(default_scenario_path()).raw))
    raw['mixture']['components'] = raw['mixture']['components'][:components]
    raw['mixture']['collocation_count'] = collocations
    raw['track_detection'].update(grid_cells=[48, 44], heading_samples=8, speed_samples=2,
                                  start_stride=2)
    raw['fleet']['count'] = sensors
    raw['optimizer'].update(random_starts=3, max_weight_change_per_step=change)
    return raw


def solve(raw: dict):
    scenario = scenario_from_mapping(raw)
    schedule = MixtureSchedule.from_scenario(scenario)
    coverage = CoverageModel.from_scenario(scenario)
    settings = OptimizerSettings.from_scenario(scenario)
    reports = []
    result = optimize_schedule(schedule, coverage, settings=settings,
                               rng=np.random.default_rng(scenario.seed),
                               progress=lambda *report: reports.append(report))
    return schedule, coverage, result, reports


def test_optimized_weights_are_feasible_and_never_below_uniform():
    schedule, coverage, result, reports = solve(small_raw())
    weights = result.schedule.weights
    assert weights.shape == (3, 4)
    assert np.all(weights >= 0.0) and np.all(weights <= 1.0)
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(result.optimized_probability >= result.uniform_probability)
    assert result.time_integrated_probability > result.uniform_time_integrated_probability
    assert [report[0] for report in reports] == [0, 1, 2]
    for index, time_s in enumerate(schedule.times_s):
        phi = coverage.component_phi(schedule.snapshot(time_s, np.full(4, 0.25)))
        assert coverage.probability(phi, weights[index]) == pytest.approx(
            result.optimized_probability[index], rel=1e-12)
        assert coverage.probability(phi, np.full(4, 0.25)) == pytest.approx(
            result.uniform_probability[index], rel=1e-12)
        best_vertex = max(coverage.probability(phi, unit) for unit in np.eye(4))
        assert result.optimized_probability[index] >= best_vertex


def test_disabled_optimizer_keeps_and_evaluates_the_scenario_weights():
    raw = small_raw()
    raw['optimizer']['enabled'] = False
    raw['mixture']['weights'] = [0.1, 0.2, 0.3, 0.4]
    schedule, coverage, result, reports = solve(raw)
    np.testing.assert_allclose(result.schedule.weights, np.tile([0.1, 0.2, 0.3, 0.4], (3, 1)))
    assert result.evaluations == 0
    for index, time_s in enumerate(schedule.times_s):
        phi = coverage.component_phi(schedule.snapshot(time_s, np.full(4, 0.25)))
        assert result.optimized_probability[index] == pytest.approx(
            coverage.probability(phi, [0.1, 0.2, 0.3, 0.4]), rel=1e-12)
    raw['optimizer']['enabled'] = 'no'
    with pytest.raises(ScenarioError, match='optimizer.enabled: expected true or false'):
        OptimizerSettings.from_scenario(scenario_from_mapping(raw))


def test_optimum_beats_a_grid_search_over_the_simplex():
    raw = small_raw(components=3, collocations=1)
    schedule, coverage, result, _ = solve(raw)
    phi = coverage.component_phi(schedule.snapshot(schedule.times_s[0], np.full(3, 1 / 3)))
    steps = 20
    best = max(coverage.probability(phi, np.array([a, b, steps - a - b]) / steps)
               for a, b in itertools.product(range(steps + 1), repeat=2) if a + b <= steps)
    assert result.optimized_probability[0] >= best - 1e-12


def test_coupling_limits_the_weight_change_between_collocation_times():
    free = solve(small_raw(components=6, collocations=4, sensors=40))[2]
    coupled = solve(small_raw(components=6, collocations=4, change=0.05, sensors=40))[2]
    assert np.max(np.abs(np.diff(free.schedule.weights, axis=0))) > 0.05
    assert np.max(np.abs(np.diff(coupled.schedule.weights, axis=0))) <= 0.05 + 1e-9
    np.testing.assert_allclose(coupled.schedule.weights.sum(axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize('joint', [False, True])
def test_backward_sweep_and_polish_improve_a_greedy_coupled_schedule(joint):
    """Component A is best at t_1 only, B nearly as good at t_1 and far better at t_2."""
    raw = small_raw(components=2, collocations=1)
    scenario = scenario_from_mapping(raw)
    schedule = MixtureSchedule.from_scenario(scenario)
    coverage = CoverageModel.from_scenario(scenario)
    phi = coverage.component_phi(schedule.at(schedule.times_s[0]))
    strong = phi[np.argmax([coverage.probability(phi, unit) for unit in np.eye(2)])]
    phis = [np.stack([strong, 0.97 * strong]), np.stack([0.3 * strong, 0.97 * strong])]
    forward = np.array([[1.0, 0.0], [0.95, 0.05]])     # what the forward sweep finds
    settings = OptimizerSettings(random_starts=2, max_weight_change_per_step=0.05,
                                 joint_coupling=joint)
    weights, evaluations = coupled_weights(coverage, phis, forward, settings=settings,
                                           rng=np.random.default_rng(0))
    assert evaluations > 0
    assert np.max(np.abs(np.diff(weights, axis=0))) <= 0.05 + 1e-9
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, atol=1e-12)

    def mean(rows):
        return np.mean([coverage.probability(p, row) for p, row in zip(phis, rows)])

    assert mean(weights) > 1.2 * mean(forward)


def test_projection_onto_bounded_simplex():
    lower, upper = np.array([0.0, 0.1, 0.2]), np.array([0.5, 0.6, 0.9])
    projected = project_to_bounds_simplex(np.array([2.0, -1.0, 0.3]), lower, upper)
    assert projected.sum() == pytest.approx(1.0)
    assert np.all(projected >= lower - 1e-12) and np.all(projected <= upper + 1e-12)
    inside = np.array([0.3, 0.3, 0.4])
    np.testing.assert_allclose(project_to_bounds_simplex(inside, lower, upper), inside)


def test_starting_points_include_uniform_previous_vertices_and_interiors():
    previous = np.array([0.7, 0.2, 0.1])
    starts = starting_points(3, previous=previous, random_starts=4,
                             rng=np.random.default_rng(0))
    assert len(starts) == 6
    np.testing.assert_allclose(starts[0], 1 / 3)
    np.testing.assert_allclose(starts[1], previous)
    assert sorted(starts[2]) == [0.0, 0.0, 1.0] and sorted(starts[4]) == [0.0, 0.0, 1.0]
    assert np.all(starts[3] > 0.0) and starts[3].sum() == pytest.approx(1.0)


@pytest.mark.parametrize('section, field, value, message', [
    ('optimizer', 'random_starts', -1, 'optimizer.random_starts: must be >= 0'),
    ('optimizer', 'max_weight_change_per_step', 0.0,
     'optimizer.max_weight_change_per_step: must be > 0'),
    ('optimizer', 'max_weight_change_per_step', float('nan'),
     'optimizer.max_weight_change_per_step: must be finite'),
    ('track_detection', 'required_detections', 0,
     'track_detection.required_detections: must be >= 1'),
    ('track_detection', 'formula', 'normal', 'track_detection.formula: expected one of'),
    ('track_detection', 'heading_distribution', [1.0, 2.0],
     "track_detection.heading_distribution: expected 'uniform' or a list of 8"),
    ('track_detection', 'target_speed_max_mps', 0.5,
     'track_detection.target_speed_max_mps: must be >= target_speed_min_mps'),
    ('track_detection', 'grid_cells', [1, 40], r'track_detection.grid_cells\[0\]: must be >= 2'),
    ('optimizer', 'joint_coupling', 'yes', 'optimizer.joint_coupling: expected true or false'),
])
def test_scenario_validation_names_the_field(section, field, value, message):
    raw = small_raw()
    raw[section][field] = value
    with pytest.raises(ScenarioError, match=message):
        scenario = scenario_from_mapping(raw)
        CoverageModel.from_scenario(scenario)
        OptimizerSettings.from_scenario(scenario)


def test_the_cache_key_follows_what_the_solution_depends_on():
    raw = small_raw()
    key = cache_key(scenario_from_mapping(raw))
    assert cache_key(scenario_from_mapping(copy.deepcopy(raw))) == key
    unrelated = copy.deepcopy(raw)
    unrelated['planner']['repulsion_gain'] = 1.0
    assert cache_key(scenario_from_mapping(unrelated)) == key
    unrelated['fleet']['sampling_draw'] = 3          # a draw of a sampled deployment
    assert cache_key(scenario_from_mapping(unrelated)) == key
    for edit in (lambda r: r['optimizer'].update(random_starts=5),
                 lambda r: r['track_detection'].update(start_stride=3),
                 lambda r: r['fleet'].update(fov_radius_m=4000.0),
                 lambda r: r.update(seed=8)):
        changed = copy.deepcopy(raw)
        edit(changed)
        assert cache_key(scenario_from_mapping(changed)) != key


def test_a_saved_result_loads_back_only_for_its_schedule(tmp_path):
    schedule, _, result, _ = solve(small_raw())
    path = tmp_path / 'weights.npz'
    save_result(result, path)
    loaded = load_result(path, schedule)
    np.testing.assert_array_equal(loaded.schedule.weights, result.schedule.weights)
    np.testing.assert_array_equal(loaded.optimized_probability, result.optimized_probability)
    assert (loaded.evaluations, loaded.elapsed_s) == (result.evaluations, result.elapsed_s)
    other = MixtureSchedule.from_scenario(scenario_from_mapping(small_raw(collocations=4)))
    with pytest.raises(ValueError, match='shaped for another schedule'):
        load_result(path, other)
    path.write_bytes(b'garbage')
    with pytest.raises(ValueError, match='not an optimization result'):
        load_result(path, schedule)
