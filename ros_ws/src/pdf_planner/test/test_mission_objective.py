"""Tests of the mission objective: P_t of the fleet predicted to move from its start
toward f* at its speed (core.reachability.predicted_fleet, mission_probability)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_optimizer import small_raw, solve
from test_optimizer_reachability import transport_cost_m

from pdf_planner.core.detection.coverage import CoverageModel
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.detection.optimizer import optimize_schedule, replan_schedule
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings
from pdf_planner.core.detection.results import cache_key
from pdf_planner.core.detection.reachability import (FleetStart, best_for_mission,
                                                     mission_probability, predicted_fleet)
from pdf_planner.core.scenario import ScenarioError, scenario_from_mapping

COMPONENTS = 6
COLLOCATIONS = 4


@pytest.fixture(scope='module')
def small():
    """The cut-down paper scenario: schedule, coverage, the deployment and eq. 10's phi."""
    scenario = scenario_from_mapping(small_raw(components=COMPONENTS, collocations=COLLOCATIONS))
    schedule = MixtureSchedule.from_scenario(scenario)
    coverage = CoverageModel.from_scenario(scenario)
    uniform = np.full(COMPONENTS, 1.0 / COMPONENTS)
    phis = [coverage.component_phi(schedule.snapshot(float(time_s), uniform))
            for time_s in schedule.times_s]
    return schedule, coverage, FleetStart.from_scenario(scenario), phis


def eq10(coverage, phis, weights) -> float:
    """Time-integrated P_t of f* itself (the objective of NLP 10)."""
    return float(np.mean([coverage.probability(phi, row) for phi, row in zip(phis, weights)]))


def hold(component: int) -> np.ndarray:
    return np.tile(np.eye(COMPONENTS)[component], (COLLOCATIONS, 1))


def test_the_predicted_fleet_leaves_from_its_start_and_arrives_at_f_star(small):
    schedule, _, start, _ = small
    weights = np.array([0.5, 0.0, 0.2, 0.0, 0.3, 0.0])
    at_start = predicted_fleet(schedule, weights, start.time_s, start)
    shares = {tuple(mean): 0.0 for mean in start.positions_m}
    for mean, weight in zip(at_start.means, at_start.weights):
        shares[tuple(mean)] += weight
    np.testing.assert_allclose(list(shares.values()), 1.0 / len(start.positions_m), rtol=1e-9)
    late_s = float(schedule.times_s[-1])
    arrived = predicted_fleet(schedule, weights, late_s, dataclasses.replace(start,
                                                                             speed_mps=1e6))
    _, _, points = arrived.grid_points(40, 36)
    target = schedule.snapshot(late_s, weights)
    np.testing.assert_allclose(arrived.density(points), target.density(points), rtol=1e-9,
                               atol=1e-18)


def test_a_fleet_there_at_once_detects_what_eq_10_credits(small):
    schedule, coverage, start, phis = small
    instant = dataclasses.replace(start, speed_mps=1e6)
    weights = np.array([[0.5, 0.5, 0, 0, 0, 0], [0, 1.0, 0, 0, 0, 0], [0, 0.2, 0.8, 0, 0, 0],
                        [0, 0, 0, 0, 0.6, 0.4]])
    assert mission_probability(coverage, schedule, weights, instant) == pytest.approx(
        eq10(coverage, phis, weights), rel=1e-7)     # the plans' LP tolerance, 1e-10 per share


def test_transit_costs_detection_and_favours_the_component_the_fleet_reaches_first(small):
    """The deployment line is 19-83 km from the six means on average: every hold detects less
    than eq. 10 credits, the nearest loses the smallest share, and the best hold for the mission
    is nearer the deployment than eq. 10's best."""
    schedule, coverage, start, phis = small
    distances_km = np.array([np.mean(np.linalg.norm(
        start.positions_m - schedule.components_at(start.time_s)[0][component], axis=1)) / 1000
        for component in range(COMPONENTS)])
    credited = np.array([eq10(coverage, phis, hold(component))
                         for component in range(COMPONENTS)])
    detected = np.array([mission_probability(coverage, schedule, hold(component), start)
                         for component in range(COMPONENTS)])
    assert np.all(detected < credited)
    assert np.argmax(detected / credited) == np.argmin(distances_km)
    assert distances_km[np.argmax(detected)] < distances_km[np.argmax(credited)]
    faster = dataclasses.replace(start, speed_mps=2.0 * start.speed_mps)
    farthest = int(np.argmax(distances_km))
    assert mission_probability(coverage, schedule, hold(farthest), faster) > detected[farthest]


def mission_raw(**optimizer) -> dict:
    raw = small_raw(components=COMPONENTS, collocations=COLLOCATIONS)
    raw['optimizer'].update(objective='mission', **optimizer)
    return raw


def test_the_mission_objective_keeps_the_schedule_the_fleet_detects_most_with(small):
    """Among eq. 10's solution and the components held alone; its consecutive snapshots no
    farther apart than the fleet moves (the transport cost, by the test's own LP)."""
    schedule, coverage, start, phis = small
    paper = solve(small_raw(components=COMPONENTS, collocations=COLLOCATIONS))[2]
    chosen = solve(mission_raw())[2]
    weights = chosen.schedule.weights
    candidates = [paper.schedule.weights] + [hold(component) for component in range(COMPONENTS)]
    values = [mission_probability(coverage, schedule, candidate, start)
              for candidate in candidates]
    assert mission_probability(coverage, schedule, weights, start) == pytest.approx(max(values))
    assert max(values) > values[0]          # the paper's NLP is not what the fleet gets most from
    means = [schedule.components_at(float(time_s))[0] for time_s in schedule.times_s]
    budget_m = start.speed_mps * np.diff(schedule.times_s)
    for k in range(COLLOCATIONS - 1):
        assert transport_cost_m(means[k], weights[k], means[k + 1],
                                weights[k + 1]) <= budget_m[k] * (1.0 + 1e-6)
    np.testing.assert_allclose(chosen.optimized_probability,
                               [coverage.probability(phi, row) for phi, row in zip(phis, weights)],
                               rtol=1e-12)


def test_a_replan_from_a_moved_fleet_holds_what_it_now_reaches_first(small):
    schedule, coverage, start, phis = small
    scenario = scenario_from_mapping(mission_raw(replan_period_s=3600.0))
    settings = OptimizerSettings.from_scenario(scenario)
    plan = optimize_schedule(schedule, coverage, settings=settings,
                             rng=np.random.default_rng(scenario.seed), phis=phis)
    replan_s = float(schedule.times_s[0])
    means = schedule.components_at(replan_s)[0]
    planned = int(np.argmax(plan.schedule.weights[-1]))
    elsewhere = int(np.argmax(np.linalg.norm(means - means[planned], axis=1)))
    moved = FleetStart(positions_m=means[elsewhere] + (start.positions_m - start.positions_m.mean(
        axis=0)) * 0.1, time_s=replan_s, speed_mps=start.speed_mps)
    replanned = replan_schedule(plan, coverage, phis, moved, settings=settings)
    np.testing.assert_array_equal(replanned.schedule.weights[0], plan.schedule.weights[0])
    horizon = schedule.after(replan_s)
    later = replanned.schedule.weights[1:]
    assert (mission_probability(coverage, horizon, later, moved)
            > mission_probability(coverage, horizon, plan.schedule.weights[1:], moved))
    assert int(np.argmax(later[-1])) != planned


def test_the_objective_is_validated_and_keys_the_cache():
    with pytest.raises(ScenarioError, match='optimizer.objective: expected one of'):
        OptimizerSettings.from_scenario(scenario_from_mapping(mission_raw() | {
            'optimizer': {**mission_raw()['optimizer'], 'objective': 'fleet'}}))
    sampled = mission_raw()
    sampled['fleet']['initial_positions'] = 'sampled'
    with pytest.raises(ScenarioError, match='optimizer.objective: needs a deployment'):
        OptimizerSettings.from_scenario(scenario_from_mapping(sampled))
    settings = OptimizerSettings.from_scenario(scenario_from_mapping(
        mission_raw(replan_period_s=1800.0)))
    assert settings.reachable_from is None and settings.fleet_start is settings.mission_from
    paper_raw = small_raw(components=COMPONENTS, collocations=COLLOCATIONS)
    assert cache_key(scenario_from_mapping(paper_raw)) != cache_key(
        scenario_from_mapping(mission_raw()))


def test_the_plan_in_force_stays_unless_beaten_by_the_margin(small):
    schedule, coverage, start, _ = small
    candidates = [hold(component) for component in range(COMPONENTS)]
    best, values = best_for_mission(coverage, schedule, candidates, start)
    order = np.argsort(values)[::-1]
    assert best is candidates[order[0]]
    incumbent = [candidates[order[1]], candidates[order[0]]]
    gain = values[order[0]] / values[order[1]] - 1.0
    assert best_for_mission(coverage, schedule, incumbent, start,
                            margin=0.5 * gain)[0] is incumbent[1]
    assert best_for_mission(coverage, schedule, incumbent, start,
                            margin=2.0 * gain)[0] is incumbent[0]
