"""A planner's memory of its latched inputs: snapshots by validity, obstacles by sensing time."""
from __future__ import annotations

import numpy as np
import pytest

from pdf_planner.core.planning.inputs import ObstacleMemory, SnapshotHistory
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.scenario import Roi

ROI = Roi(length_x_m=60000.0, length_y_m=40000.0)
SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]) * 1000.0


def snapshot(roi: Roi = ROI) -> GaussianMixture:
    return GaussianMixture(means=[[20000.0, 20000.0]], covariances=[np.eye(2) * 1e7],
                           weights=[1.0], roi=roi)


def test_the_snapshot_valid_at_a_time_is_found_and_only_the_last_few_are_kept():
    history = SnapshotHistory(ROI, keep=2)
    first, second, third = snapshot(), snapshot(), snapshot()
    history.add(first, time_s=0.0, valid_until_s=60.0)
    history.add(second, time_s=60.0, valid_until_s=120.0)
    assert history.at(30.0) is first and history.at(60.0) is second
    assert history.at(500.0) is None                    # not published yet: wait
    history.add(third, time_s=120.0, valid_until_s=180.0)
    assert len(history) == 2 and history.at(30.0) is second    # the oldest dropped
    again = snapshot()
    history.add(again, time_s=120.0, valid_until_s=180.0)      # the same time: replaced
    assert len(history) == 2 and history.at(150.0) is again


def test_an_empty_validity_or_another_roi_is_refused():
    history = SnapshotHistory(ROI, keep=4)
    with pytest.raises(ValueError, match='valid_until_s'):
        history.add(snapshot(), time_s=60.0, valid_until_s=60.0)
    with pytest.raises(ValueError, match='ROI differs'):
        history.add(snapshot(Roi(length_x_m=50000.0, length_y_m=40000.0)), time_s=0.0,
                    valid_until_s=60.0)
    assert len(history) == 0


def test_obstacles_are_given_once_a_map_holds_as_many_as_the_step_knows_and_by_time():
    memory = ObstacleMemory()
    memory.add(1, sensed_s=50.0, vertices=SQUARE + 5000.0)
    memory.add(0, sensed_s=10.0, vertices=SQUARE)
    memory.map_held(2)
    assert memory.at(3, 100.0) is None                  # the step knows of 3: wait for them
    at_30 = memory.at(2, 30.0)
    assert len(at_30) == 1 and np.array_equal(at_30[0], SQUARE)
    assert [polygon[0, 0] for polygon in memory.at(2, 100.0)] == [0.0, 5000.0]   # by id
    memory.map_held(1)                                   # a shorter map undoes nothing
    assert memory.entries == 2 and memory.version == 2


def test_obstacles_asked_again_for_a_step_are_the_same_until_one_is_taken():
    memory = ObstacleMemory()
    memory.add(0, sensed_s=10.0, vertices=SQUARE)
    memory.map_held(1)
    first = memory.at(1, 30.0)
    assert memory.at(1, 30.0) is first                  # the next planner of the process
    assert memory.at(0, 5.0) == []                      # another time: asked afresh
    memory.add(2, sensed_s=20.0, vertices=SQUARE + 9000.0)
    memory.map_held(2)
    again = memory.at(2, 30.0)
    assert again is not first and [polygon[0, 0] for polygon in again] == [0.0, 9000.0]


def test_the_same_obstacles_at_later_steps_come_as_the_same_list_and_a_change_as_a_new_one():
    memory = ObstacleMemory()
    memory.add(0, sensed_s=10.0, vertices=SQUARE)
    memory.add(1, sensed_s=50.0, vertices=SQUARE + 5000.0)
    memory.map_held(2)
    at_20 = memory.at(2, 20.0)
    assert len(at_20) == 1
    assert memory.at(2, 30.0) is at_20                  # a later step, still obstacle 0 alone
    at_60 = memory.at(2, 60.0)                          # obstacle 1 sensed by then: a change
    assert at_60 is not at_20 and len(at_60) == 2
    assert memory.at(2, 90.0) is at_60                  # all of them, at any later time
    assert memory.at(2, 20.0) == at_20 and memory.at(2, 20.0) is not at_60   # an earlier step
    memory.add(1, sensed_s=50.0, vertices=SQUARE + 6000.0)  # taken again: another list
    replaced = memory.at(2, 90.0)
    assert replaced is not at_60 and replaced[1][0, 0] == 6000.0
