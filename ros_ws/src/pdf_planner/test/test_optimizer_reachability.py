"""Tests of the reachable NLP (optimizer.reachability, issue 18), its constraint checked by an LP
of the test's own, and of the paper's NLP unchanged without it."""
from __future__ import annotations

import copy

import numpy as np
import pytest
from scipy.optimize import linprog
from test_optimizer import small_raw, solve

from pdf_planner.core.deployment import Deployment
from pdf_planner.core.mixture import MixtureSchedule
from pdf_planner.core.optimizer import OptimizerSettings, cache_key
from pdf_planner.core.reachability import FleetStart, ReachableSet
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
