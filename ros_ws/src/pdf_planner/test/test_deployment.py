"""Where the fleet starts: listed positions checked, a grid for any size, sampled positions drawn
from f*(x, t_0)."""
from __future__ import annotations

import copy

import numpy as np
import pytest

from pdf_planner.core.vehicle.deployment import Deployment, sample_positions, wall_distance
from pdf_planner.core.geometry.polygons import polygon_distances
from pdf_planner.core.simulation.mission import MissionSetup
from pdf_planner.core.density.mixture import GaussianMixture, MixtureSchedule
from pdf_planner.core.scenario import (Roi, ScenarioError, default_scenario_path,
                                       deploy_counted_fleet, load_scenario, scenario_from_mapping)
from pdf_planner.core.simulation.validation import validate_mission

ROI = Roi(length_x_m=60000.0, length_y_m=40000.0)
SQUARE = np.array([[18000.0, 18000.0], [22000.0, 18000.0], [22000.0, 22000.0],
                   [18000.0, 22000.0]])


def paper_raw() -> dict:
    return copy.deepcopy(dict(load_scenario(default_scenario_path()).raw))


def with_fleet(**fleet) -> dict:
    raw = paper_raw()
    raw['fleet'].update(fleet)
    return raw


def test_sampled_positions_are_deterministic_and_clear_of_obstacles_walls_and_each_other():
    mixture = GaussianMixture(means=[[20000.0, 20000.0], [40000.0, 20000.0]],
                              covariances=[np.eye(2) * 4e7] * 2, weights=[0.5, 0.5], roi=ROI)

    def draw(seed: int) -> np.ndarray:
        return sample_positions(mixture, count=12, seed=seed, polygons=[SQUARE],
                                clearance_m=1000.0, separation_m=2000.0)

    first = draw(7)
    assert first.shape == (12, 2) and np.array_equal(first, draw(7))
    assert not np.array_equal(first, draw(8))
    assert np.all(polygon_distances(first, SQUARE) > 1000.0)
    assert min(wall_distance(point, ROI) for point in first) > 1000.0
    gaps = np.hypot(*(first[:, None] - first[None]).transpose(2, 0, 1))
    assert gaps[np.triu_indices(12, 1)].min() > 2000.0


def test_a_fleet_that_cannot_be_placed_is_refused():
    tight = GaussianMixture(means=[[20000.0, 20000.0]], covariances=[np.eye(2) * 1e6],
                            weights=[1.0], roi=ROI)
    with pytest.raises(ValueError, match='could not place 12 AUVs'):
        sample_positions(tight, count=12, seed=1, polygons=[], clearance_m=0.0,
                         separation_m=5000.0)


def test_the_paper_mission_keeps_its_listed_line():
    scenario = load_scenario(default_scenario_path())
    deployment = Deployment.from_scenario(scenario)
    assert deployment.rule == 'listed' and not deployment.needs_goal_pdf
    np.testing.assert_array_equal(deployment.positions(),
                                  scenario.settings.fleet.initial_positions_m)


@pytest.mark.parametrize('index, point, message', [
    (3, [95000.0, 10000.0], r'initial_positions_m\[3\].*outside the ROI'),
    (2, [24000.0, 30000.0], r'initial_positions_m\[2\].*inside obstacles.polygons_m\[0\]'),
    (5, [21500.0, 30000.0], r'initial_positions_m\[5\].*500 m from obstacles.polygons_m\[0\]'),
    (1, [8000.0, 8050.0], r'initial_positions_m\[1\]: 50 m from AUV 0'),
])
def test_listed_starts_outside_w_in_an_obstacle_or_on_another_auv_are_refused(
        index, point, message):
    raw = paper_raw()
    raw['fleet']['initial_positions_m'][index] = point
    with pytest.raises(ScenarioError, match=message):
        Deployment.from_scenario(scenario_from_mapping(raw))
    with pytest.raises(ScenarioError, match=message):
        validate_mission(scenario_from_mapping(raw))


def test_an_unknown_rule_is_refused_with_the_choices():
    with pytest.raises(ScenarioError, match=r"fleet.initial_positions: expected one of \("):
        Deployment.from_scenario(scenario_from_mapping(with_fleet(initial_positions='random')))


def test_a_sampled_fleet_is_drawn_from_the_goal_pdf_given_and_needs_one():
    raw = with_fleet(initial_positions='sampled')
    del raw['fleet']['initial_positions_m']
    scenario = scenario_from_mapping(raw)
    deployment = Deployment.from_scenario(scenario)
    assert deployment.needs_goal_pdf
    with pytest.raises(ValueError, match='sampled needs the goal PDF'):
        deployment.positions()
    schedule = MixtureSchedule.from_scenario(scenario)
    heavy = np.zeros(schedule.component_count)
    heavy[6] = 1.0
    goal_pdf = schedule.snapshot(0.0, heavy)       # all on component 6, at (58.1, 43.8) km
    setup = MissionSetup.from_scenario(scenario, goal_pdf=goal_pdf)
    positions = setup.dynamics.positions_m
    np.testing.assert_array_equal(positions, deployment.positions(goal_pdf))
    assert np.linalg.norm(positions.mean(axis=0) - [58100.0, 43800.0]) < 8000.0
    assert all(polygon_distances(positions, polygon).min() > 1000.0
               for polygon in deployment.polygons)
    validate_mission(scenario)                     # tried on the scenario's own mixture


def test_sampled_draws_are_reproducible_distinct_and_draw_0_is_the_scenario_seed_s():
    raw = with_fleet(initial_positions='sampled')
    schedule = MixtureSchedule.from_scenario(scenario_from_mapping(raw))
    goal_pdf = schedule.at(0.0)

    def deployed(draw: int) -> np.ndarray:
        raw['fleet']['sampling_draw'] = draw
        return Deployment.from_scenario(scenario_from_mapping(raw)).positions(goal_pdf)

    deployment = Deployment.from_scenario(scenario_from_mapping(raw))
    # Draw 0 is the deployment the scenario seed drew before draws were numbered.
    np.testing.assert_array_equal(deployed(0), sample_positions(
        goal_pdf, count=12, seed=7, polygons=deployment.polygons,
        clearance_m=deployment.clearance_m, separation_m=deployment.separation_m))
    fleets = [deployed(draw) for draw in range(4)]
    np.testing.assert_array_equal(fleets[3], deployed(3))
    np.testing.assert_array_equal(fleets[2], deployment.sampled(goal_pdf, 2))
    assert len({fleet.tobytes() for fleet in fleets}) == 4
    for value, message in [(-1, 'must be >= 0'), (1.5, 'expected an integer')]:
        raw['fleet']['sampling_draw'] = value
        with pytest.raises(ScenarioError, match=rf'fleet\.sampling_draw: {message}'):
            Deployment.from_scenario(scenario_from_mapping(raw))


def test_validation_refuses_a_sampled_fleet_that_the_scenario_cannot_place():
    raw = with_fleet(initial_positions='sampled', clearance_m=30000.0)
    with pytest.raises(ScenarioError, match='could not place 12 AUVs'):
        validate_mission(scenario_from_mapping(raw))


@pytest.mark.parametrize('count', [1, 13, 50, 200])
def test_a_grid_fleet_of_any_size_lies_in_w_clear_of_the_obstacles_and_apart(count):
    scenario = scenario_from_mapping(with_fleet(count=count, initial_positions='grid'))
    deployment = Deployment.from_scenario(scenario)
    positions = deployment.positions()
    assert positions.shape == (count, 2)
    np.testing.assert_array_equal(positions, Deployment.from_scenario(scenario).positions())
    assert all(scenario.roi.contains(point) for point in positions)
    for polygon in deployment.polygons:
        assert np.all(polygon_distances(positions, polygon) > deployment.clearance_m)
    if count > 1:
        gaps = np.hypot(*(positions[:, None] - positions[None]).transpose(2, 0, 1))
        assert gaps[np.triu_indices(count, 1)].min() > 2000.0     # cells of kilometres
    validate_mission(scenario)


def test_a_grid_too_fine_for_the_collision_distance_is_refused():
    raw = with_fleet(count=500, initial_positions='grid')
    raw['obstacles']['collision_distance_m'] = 4000.0
    with pytest.raises(ScenarioError, match='grid cannot place 500 AUVs more than 4000 m apart'):
        Deployment.from_scenario(scenario_from_mapping(raw))


def test_a_listed_fleet_of_another_size_is_refused_with_the_rules_that_fit():
    with pytest.raises(ScenarioError, match=r'12 positions listed for fleet.count = 13; list '
                       r'13, or deploy by a rule: fleet.initial_positions: grid or sampled'):
        Deployment.from_scenario(scenario_from_mapping(with_fleet(count=13)))


def test_a_fleet_resized_on_the_command_line_alone_is_deployed_on_the_grid():
    raw = with_fleet(count=200)
    assert 'deploying on the grid' in deploy_counted_fleet(raw, ['fleet.count=200'])
    assert raw['fleet']['initial_positions'] == 'grid'
    assert Deployment.from_scenario(scenario_from_mapping(raw)).positions().shape == (200, 2)
    for assignments in (['fleet.count=200', 'fleet.initial_positions=sampled'],
                        ['fleet.speed_mps=1.5']):
        untouched = with_fleet(count=200)
        assert deploy_counted_fleet(untouched, assignments) == ''
        assert untouched['fleet']['initial_positions'] == 'listed'
    same_size = paper_raw()
    assert deploy_counted_fleet(same_size, ['fleet.count=12']) == ''
