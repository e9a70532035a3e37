"""Goals picked from f* (greedy maxima with cut-outs) and assigned to the AUVs (Hungarian)."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from pdf_planner.core.geometry.polygons import polygon_distances
from pdf_planner.core.planning.goals import GoalAssignment, GoalSettings
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.scenario import Roi, ScenarioError
from pdf_planner.core.scenario.settings import build_section

ROI = Roi(length_x_m=60000.0, length_y_m=40000.0)
KM = 1000.0


def gaussians(*means_km: tuple[float, float], sigma_km: float = 4.0,
              weights: list[float] | None = None) -> GaussianMixture:
    count = len(means_km)
    return GaussianMixture(means=np.array(means_km) * KM,
                           covariances=[np.eye(2) * (sigma_km * KM) ** 2] * count,
                           weights=weights or [1.0 / count] * count, roi=ROI)


def test_the_first_goal_is_the_densest_free_cell_and_the_next_ones_respect_the_exclusion():
    goals = GoalAssignment(GoalSettings(exclusion_m=5000.0), ROI)
    picked = goals.pick(gaussians((30.0, 20.0)), 6)
    assert np.linalg.norm(picked[0] - [30 * KM, 20 * KM]) < 1 * KM        # the mode's cell
    gaps = [np.linalg.norm(a - b) for a, b in itertools.combinations(picked, 2)]
    assert min(gaps) > 5000.0
    assert max(np.linalg.norm(picked - [30 * KM, 20 * KM], axis=1)) < 12 * KM   # around it


def test_a_second_mode_gets_goals_once_the_first_is_cut_out():
    mixture = gaussians((15.0, 20.0), (45.0, 20.0), weights=[0.6, 0.4])
    picked = GoalAssignment(GoalSettings(exclusion_m=5000.0), ROI).pick(mixture, 8)
    east = picked[:, 0] > 30 * KM
    assert not east[0]                      # the heavier mode first
    assert 2 <= east.sum() <= 6             # both modes hold goals


def test_goals_keep_clear_of_the_walls_and_of_known_obstacles():
    goals = GoalAssignment(GoalSettings(clearance_m=5000.0), ROI)
    square = np.array([[26.0, 16.0], [34.0, 16.0], [34.0, 24.0], [26.0, 24.0]]) * KM
    mixture = gaussians((30.0, 20.0), (3.0, 3.0), weights=[0.9, 0.1])   # one by a corner
    assert polygon_distances(goals.pick(mixture, 1)[0], square) < 0.0   # unknown: on the mode
    goals.set_obstacles([square], grown_by_m=50.0)
    picked = goals.pick(mixture, 10)
    assert np.all(picked >= 5000.0) and np.all(picked <= [55 * KM, 35 * KM])
    assert np.all(polygon_distances(picked, square) > 5050.0)


def test_more_auvs_than_disks_fit_still_get_a_goal_each():
    small = Roi(length_x_m=12000.0, length_y_m=12000.0)
    mixture = GaussianMixture(means=[[6000.0, 6000.0]], covariances=[np.eye(2) * 9e6],
                              weights=[1.0], roi=small)
    goals = GoalAssignment(GoalSettings(exclusion_m=5000.0, clearance_m=1000.0), small)
    picked = goals.pick(mixture, 20)
    assert len(picked) == 20 and len({tuple(goal) for goal in picked}) == 20


def test_assignment_minimizes_the_total_squared_distance():
    mixture = gaussians((10.0, 20.0), (50.0, 20.0), sigma_km=2.0)
    goals = GoalAssignment(GoalSettings(exclusion_m=5000.0), ROI)
    steered = np.array([[48.0, 30.0], [12.0, 8.0]]) * KM     # AUV 0 east, AUV 1 west
    goals.update(mixture, steered)
    assert goals.goal_of(0)[0] > 30 * KM and goals.goal_of(1)[0] < 30 * KM
    cost = sum(np.sum((steered[auv] - goals.goal_of(auv)) ** 2) for auv in (0, 1))
    swapped = (np.sum((steered[0] - goals.goal_of(1)) ** 2)
               + np.sum((steered[1] - goals.goal_of(0)) ** 2))
    assert cost < swapped


def test_every_planner_computes_the_same_assignment_and_unsteered_auvs_get_none():
    mixture = gaussians((20.0, 20.0), (40.0, 25.0))
    rng = np.random.default_rng(3)
    steered = rng.uniform([0.0, 0.0], [60000.0, 40000.0], (6, 2))
    steered[4] = np.nan                                        # stale: not steered
    answers = []
    for _ in range(6):                                         # one GoalAssignment per planner
        goals = GoalAssignment(GoalSettings(), ROI)
        goals.update(mixture, steered)
        answers.append({auv: tuple(goal) for auv, goal in goals.goal_by_id.items()})
    assert all(answer == answers[0] for answer in answers)
    assert sorted(answers[0]) == [0, 1, 2, 3, 5]
    assert len(set(answers[0].values())) == 5


def test_goals_are_kept_until_the_snapshot_or_the_steered_set_changes():
    mixture = gaussians((30.0, 20.0))
    goals = GoalAssignment(GoalSettings(), ROI)
    steered = np.array([[10.0, 10.0], [50.0, 30.0]]) * KM
    goals.update(mixture, steered)
    first = goals.goals
    goals.update(mixture, steered + 3000.0)                    # moved: same goals kept
    assert goals.goals is first
    steered[1] = np.nan
    goals.update(mixture, steered)                             # one fewer AUV: picked again
    assert len(goals.goals) == 1 and goals.goal_of(1) is None
    goals.update(gaussians((30.0, 20.0)), steered)             # a new snapshot: picked again
    assert goals.goals is not first


def test_the_same_read_only_positions_again_are_not_looked_at(monkeypatch):
    """The planners of a process pass one shared read-only array per step (fleet_view): it
    cannot have changed, so its NaN rows are not compared again; a writeable one is."""
    mixture = gaussians((30.0, 20.0))
    goals = GoalAssignment(GoalSettings(), ROI)
    steered = np.array([[10.0, 10.0], [50.0, 30.0]]) * KM
    steered.flags.writeable = False
    goals.update(mixture, steered)
    looked = []
    monkeypatch.setattr(np, 'isnan', lambda values: looked.append(1) or ~np.isfinite(values))
    goals.update(mixture, steered)
    assert not looked
    writeable = steered.copy()
    goals.update(mixture, writeable)
    writeable[1] = np.nan                       # changed in place: seen, and picked again
    goals.update(mixture, writeable)
    assert len(looked) == 2 and len(goals.goals) == 1


def test_goal_settings_are_validated():
    assert build_section(GoalSettings, None, 'planner.goals') == GoalSettings()
    assert build_section(GoalSettings, {'exclusion_m': 2500.0},
                         'planner.goals').exclusion_m == 2500.0
    with pytest.raises(ScenarioError, match='planner.goals.cell_m: must be > 0'):
        build_section(GoalSettings, {'cell_m': 0.0}, 'planner.goals')
    with pytest.raises(ScenarioError, match='planner.goals.clearance_m: must be >= 0'):
        build_section(GoalSettings, {'clearance_m': -1.0}, 'planner.goals')
    with pytest.raises(ScenarioError, match='planner.goals: expected a mapping'):
        build_section(GoalSettings, [1.0], 'planner.goals')
