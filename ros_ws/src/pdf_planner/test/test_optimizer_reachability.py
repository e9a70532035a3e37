"""Tests of the reachable NLP (optimizer.reachability), its constraint checked by an LP
of the test's own, and of the paper's NLP unchanged without it."""
from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest
from scipy.optimize import linprog
from test_optimizer import small_raw, solve

from pdf_planner.core.detection.coverage import CoverageModel
from pdf_planner.core.vehicle.deployment import Deployment
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.detection.optimizer import collocation_phi, replan_schedule
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings, replan_times
from pdf_planner.core.detection.results import cache_key
from pdf_planner.core.detection.reachability import FleetStart, ReachableSet
from pdf_planner.core.scenario import ScenarioError, scenario_from_mapping

RELATIVE_TOLERANCE = 1e-6
"""A transport cost may exceed its budget by this share (the LPs' tolerances are 1e-10)."""


def transport_cost_m(sources_m, source_masses, targets_m, target_masses) -> float:
    """Earth mover's cost [m] between two sets of point masses, by a dense LP."""
    costs = np.linalg.norm(np.asarray(sources_m)[:, None] - np.asarray(targets_m)[None], axis=-1)
    rows, columns = costs.shape
    marginals = np.vstack([np.kron(np.eye(rows), np.ones(columns)),
                           np.kron(np.ones(rows), np.eye(columns))])
    solution = linprog(costs.ravel(), A_eq=marginals,
                       b_eq=np.concatenate([source_masses, target_masses]), bounds=(0.0, None),
                       method='highs')
    assert solution.status == 0
    return float(solution.fun)


def leg_costs_m(raw: dict, schedule: MixtureSchedule, weights: np.ndarray) -> np.ndarray:
    """Transport cost of each leg: the deployment (1/n per AUV) to t_1, then t_k to t_k+1."""
    positions = Deployment.from_scenario(scenario_from_mapping(raw)).positions()
    means = [schedule.components_at(float(time_s))[0] for time_s in schedule.times_s]
    costs = [transport_cost_m(positions, np.full(len(positions), 1.0 / len(positions)),
                              means[0], weights[0])]
    costs += [transport_cost_m(means[k], weights[k], means[k + 1], weights[k + 1])
              for k in range(len(means) - 1)]
    return np.array(costs)


def reachable_raw(**options) -> dict:
    raw = small_raw(**options)
    raw['optimizer']['reachability'] = True
    return raw


def test_consecutive_snapshots_are_no_farther_apart_than_the_fleet_moves():
    """M = 4 over 9 h: V Delta t = 16.2 km, within reach of the deployment from t_1 on."""
    raw = reachable_raw(components=6, collocations=4)
    schedule, coverage, result, _ = solve(raw)
    paper = solve(small_raw(components=6, collocations=4))[2]
    budget_m = raw['fleet']['speed_mps'] * np.diff(np.concatenate(
        [[raw['time']['start_s']], schedule.times_s]))
    np.testing.assert_allclose(budget_m, 16200.0)
    costs = leg_costs_m(raw, schedule, result.schedule.weights)
    assert np.all(costs <= budget_m * (1.0 + RELATIVE_TOLERANCE))
    assert np.max(costs / budget_m) > 0.99          # the constraint binds ...
    assert np.any(leg_costs_m(raw, schedule, paper.schedule.weights) > 2.0 * budget_m)  # ... and
    assert result.time_integrated_probability < paper.time_integrated_probability   # costs P_t
    start = FleetStart.from_scenario(scenario_from_mapping(raw))
    reachable = ReachableSet(schedule, start)
    np.testing.assert_array_equal(reachable.excess_km, 0.0)
    phis = [coverage.component_phi(schedule.snapshot(float(time_s), np.full(6, 1 / 6)))
            for time_s in schedule.times_s]
    for component in range(6):      # never worse than packing the mass on one component
        weights = reachable.maximize(np.tile(np.eye(6)[component], (4, 1)))
        assert result.time_integrated_probability >= np.mean(
            [coverage.probability(phi, row) for phi, row in zip(phis, weights)])


def test_an_unreachable_first_snapshot_is_made_as_close_as_the_deployment_allows():
    """M = 18: V (t_1 - t_0) = 3.6 km, but the AUVs lie farther from the nearest component mean
    on average; that leg's budget is that average, the later legs' V Delta t."""
    raw = reachable_raw(components=5, collocations=18)
    schedule, _, result, _ = solve(raw)
    positions = Deployment.from_scenario(scenario_from_mapping(raw)).positions()
    means = schedule.components_at(float(schedule.times_s[0]))[0]
    nearest_m = np.mean(np.min(np.linalg.norm(positions[:, None] - means[None], axis=-1), axis=1))
    assert nearest_m > 3600.0
    costs = leg_costs_m(raw, schedule, result.schedule.weights)
    assert costs[0] == pytest.approx(nearest_m, rel=RELATIVE_TOLERANCE)
    assert np.all(costs[1:] <= 3600.0 * (1.0 + RELATIVE_TOLERANCE))


def test_reachability_keeps_the_coupling_bound():
    raw = reachable_raw(components=6, collocations=4, change=0.05)
    schedule, _, result, _ = solve(raw)
    weights = result.schedule.weights
    assert np.max(np.abs(np.diff(weights, axis=0))) <= 0.05 + 1e-9
    assert np.all(leg_costs_m(raw, schedule, weights) <= 16200.0 * (1.0 + RELATIVE_TOLERANCE))


@pytest.mark.parametrize('change', [None, 0.05])
def test_reachability_false_is_the_papers_nlp_to_the_bit(change):
    raw = small_raw(components=6, collocations=4, change=change, sensors=40)
    unset = solve(raw)[2]
    raw['optimizer']['reachability'] = False
    off = solve(raw)[2]
    np.testing.assert_array_equal(off.schedule.weights, unset.schedule.weights)
    np.testing.assert_array_equal(off.optimized_probability, unset.optimized_probability)
    raw['optimizer']['reachability'] = True
    raw['fleet']['initial_positions'] = 'grid'          # 40 sensors: not the 12 listed
    assert not np.array_equal(solve(raw)[2].schedule.weights, unset.schedule.weights)


def test_reachability_is_validated_by_field_name():
    raw = small_raw()
    raw['optimizer']['reachability'] = 'yes'
    with pytest.raises(ScenarioError, match='optimizer.reachability: expected true or false'):
        OptimizerSettings.from_scenario(scenario_from_mapping(raw))
    raw['optimizer']['reachability'] = True
    raw['fleet']['initial_positions'] = 'sampled'
    with pytest.raises(ScenarioError, match='optimizer.reachability: needs a deployment'):
        OptimizerSettings.from_scenario(scenario_from_mapping(raw))
    raw['fleet']['initial_positions'] = 'listed'
    raw['fleet']['speed_mps'] = 0.0
    with pytest.raises(ScenarioError, match='fleet.speed_mps: must be > 0'):
        OptimizerSettings.from_scenario(scenario_from_mapping(raw))


def test_the_cache_key_follows_reachability_and_the_fleets_start():
    raw = small_raw()
    raw['fleet']['initial_positions'] = 'grid'
    reachable = copy.deepcopy(raw)
    reachable['optimizer']['reachability'] = True
    key, reachable_key = (cache_key(scenario_from_mapping(edit)) for edit in (raw, reachable))
    assert reachable_key != key
    moved, moved_reachable = copy.deepcopy(raw), copy.deepcopy(reachable)
    for edit in (moved, moved_reachable):          # the grid deployment avoids the obstacles
        edit['obstacles']['polygons_m'][0] = [[4000.0, 4000.0], [14000.0, 4000.0],
                                              [14000.0, 14000.0], [4000.0, 14000.0]]
    assert not np.array_equal(
        *(FleetStart.from_scenario(scenario_from_mapping(edit)).positions_m
          for edit in (reachable, moved_reachable)))
    assert cache_key(scenario_from_mapping(moved)) == key
    assert cache_key(scenario_from_mapping(moved_reachable)) != reachable_key
    faster = copy.deepcopy(reachable)
    faster['fleet']['speed_mps'] = 1.5
    assert cache_key(scenario_from_mapping(faster)) != reachable_key


REPLAN_S = 12000.0
"""A replan time between t_1 = 8100 s and t_2 = 16200 s of the M = 4 schedule."""


@pytest.fixture(scope='module')
def planned():
    """The reachable plan of 6 components at M = 4, its scenario, coverage model and phis."""
    raw = reachable_raw(components=6, collocations=4)
    schedule, coverage, result, _ = solve(raw)
    phis = [collocation_phi(schedule, coverage, index) for index in range(4)]
    return scenario_from_mapping(raw), coverage, result, phis


def fleet_around(schedule: MixtureSchedule, component: int, count: int = 12) -> FleetStart:
    """count AUVs within about 2 km of a component's mean at REPLAN_S, at 2 m/s."""
    centre = schedule.components_at(REPLAN_S)[0][component]
    offsets = np.random.default_rng(1).normal(0.0, 2000.0, (count, 2))
    return FleetStart(positions_m=centre + offsets, time_s=REPLAN_S, speed_mps=2.0)


def replan(planned, start: FleetStart):
    scenario, coverage, result, phis = planned
    return replan_schedule(result, coverage, phis, start,
                           settings=OptimizerSettings.from_scenario(scenario))


def test_a_replan_keeps_the_past_and_makes_the_rest_reachable_from_the_fleet(planned):
    """From a fleet moved far east (around component 3, which the plan from the deployment
    leaves empty), the later weights move to what it can reach within V (t - t_r)."""
    scenario, coverage, result, phis = planned
    normalized = [row / row.sum() for row in np.random.default_rng(0).dirichlet(np.ones(6), 99)]
    first_row = next(row for row in normalized
                     if np.any(row / row.sum() != row))     # moved by normalizing it again
    result = dataclasses.replace(result, schedule=result.schedule.with_weights(
        np.vstack([first_row, result.schedule.weights[1:]])))
    schedule = result.schedule
    start = fleet_around(schedule, 3)
    replanned = replan((scenario, coverage, result, phis), start)
    np.testing.assert_array_equal(replanned.schedule.weights[:1], schedule.weights[:1])
    np.testing.assert_array_equal(replanned.optimized_probability[:1],
                                  result.optimized_probability[:1])
    np.testing.assert_array_equal(replanned.uniform_probability[:1],
                                  result.uniform_probability[:1])
    np.testing.assert_array_equal(replanned.schedule.times_s, schedule.times_s)
    later = replanned.schedule.weights[1:]
    np.testing.assert_allclose(later.sum(axis=1), 1.0, atol=1e-12)

    times = schedule.times_s[1:]
    budgets_m = 2.0 * np.diff(np.concatenate([[REPLAN_S], times]))
    means = [schedule.components_at(float(time_s))[0] for time_s in times]
    fleet_mass = np.full(12, 1.0 / 12)

    def legs_m(weights):
        return np.array([transport_cost_m(start.positions_m, fleet_mass, means[0], weights[0])]
                        + [transport_cost_m(means[k], weights[k], means[k + 1], weights[k + 1])
                           for k in range(len(times) - 1)])

    np.testing.assert_array_equal(ReachableSet(schedule.after(REPLAN_S), start).excess_km, 0.0)
    assert np.all(legs_m(later) <= budgets_m * (1.0 + RELATIVE_TOLERANCE))
    assert legs_m(schedule.weights[1:])[0] > 2.0 * budgets_m[0]     # the old plan is not
    reach_m = np.linalg.norm(means[0] - start.positions_m.mean(axis=0), axis=1) <= budgets_m[0]
    assert 3 in np.flatnonzero(reach_m)
    assert later[0, reach_m].sum() > 0.5 > schedule.weights[1, reach_m].sum()


def test_a_replan_is_deterministic_and_needs_a_later_collocation_time(planned):
    _, _, result, _ = planned
    start = fleet_around(result.schedule, 2)
    first, again = replan(planned, start), replan(planned, start)
    np.testing.assert_array_equal(first.schedule.weights, again.schedule.weights)
    np.testing.assert_array_equal(first.optimized_probability, again.optimized_probability)
    assert not np.array_equal(first.schedule.weights, result.schedule.weights)
    at_the_end = FleetStart(positions_m=start.positions_m, time_s=32400.0, speed_mps=2.0)
    assert replan(planned, at_the_end) is result
    nobody = FleetStart(positions_m=np.zeros((0, 2)), time_s=REPLAN_S, speed_mps=2.0)
    with pytest.raises(ValueError, match='no active AUV'):
        replan(planned, nobody)


def test_a_fleet_that_lost_auvs_is_planned_for_with_its_own_size(planned):
    """P_t (eq. 8) of the re-solved times counts the 5 AUVs left; phi (eq. 7) does not depend
    on n, so the phis of the 12-AUV model serve."""
    scenario, coverage, result, phis = planned
    replanned = replan(planned, fleet_around(result.schedule, 2, count=5))
    five = CoverageModel.from_scenario(scenario, sensor_count=5)
    np.testing.assert_array_equal(collocation_phi(result.schedule, five, 1), phis[1])
    for index in (1, 2, 3):
        row = replanned.schedule.weights[index]
        assert replanned.optimized_probability[index] == pytest.approx(
            five.probability(phis[index], row), rel=1e-12)
        assert replanned.optimized_probability[index] < coverage.probability(phis[index], row)
        assert replanned.uniform_probability[index] == pytest.approx(
            five.probability(phis[index], np.full(6, 1 / 6)), rel=1e-12)


def test_the_replan_period_is_validated_by_field_name():
    raw = reachable_raw()
    raw['optimizer']['replan_period_s'] = 1800
    settings = OptimizerSettings.from_scenario(scenario_from_mapping(raw))
    assert settings.replan_period_s == 1800.0
    assert OptimizerSettings.from_scenario(scenario_from_mapping(reachable_raw())
                                           ).replan_period_s is None
    for value, message in [(0.0, 'must be > 0'), (-60.0, 'must be > 0'),
                           ('hourly', 'expected a number'), (90.5, 'not a multiple of time'),
                           (float('inf'), 'must be finite')]:
        raw['optimizer']['replan_period_s'] = value
        with pytest.raises(ScenarioError, match=f'optimizer.replan_period_s: .*{message}'):
            OptimizerSettings.from_scenario(scenario_from_mapping(raw))
    raw['optimizer'].update(replan_period_s=1800.0, reachability=False)
    with pytest.raises(ScenarioError, match='optimizer.replan_period_s: needs optimizer.reach'):
        OptimizerSettings.from_scenario(scenario_from_mapping(raw))
    raw['optimizer'].update(reachability=True, enabled=False)
    with pytest.raises(ScenarioError, match='optimizer.replan_period_s: needs optimizer.enab'):
        OptimizerSettings.from_scenario(scenario_from_mapping(raw))


def test_replans_fall_every_period_strictly_before_the_end():
    span = scenario_from_mapping(small_raw()).time          # 0 to 32400 s at 1 s steps
    assert replan_times(span, None) == {}
    assert replan_times(span, 5000.0) == {step: float(step) for step in
                                          (5000, 10000, 15000, 20000, 25000, 30000)}
    assert list(replan_times(span, 1800.0)) == list(range(1800, 32400, 1800))   # not t_f
    assert replan_times(span, 32400.0) == {}
    raw = small_raw()
    raw['time'].update(start_s=100.0, step_s=2.0)
    assert replan_times(scenario_from_mapping(raw).time, 10000.0) == {
        5000: 10100.0, 10000: 20100.0, 15000: 30100.0}


def test_the_replan_period_does_not_change_the_cache_key():
    """The cached solution is the initial one, which the replans do not change."""
    raw = reachable_raw()
    key = cache_key(scenario_from_mapping(raw))
    raw['optimizer']['replan_period_s'] = 1800.0
    assert cache_key(scenario_from_mapping(raw)) == key
    raw['optimizer']['random_starts'] = 5
    assert cache_key(scenario_from_mapping(raw)) != key
