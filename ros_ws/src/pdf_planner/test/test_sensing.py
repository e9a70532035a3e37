"""Online obstacle sensing and collision monitoring: right range, once per detection or onset."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pdf_planner.core.scenario import Roi, default_scenario_path, load_scenario
from pdf_planner.core.vehicle.sensing import (AUV, BOUNDARY, OBSTACLE, CollisionEvent,
                                              CollisionMonitor, ObstacleSensor)

ROI = Roi(length_x_m=100.0, length_y_m=100.0)
SQUARE = np.array([[10.0, 10.0], [20.0, 10.0], [20.0, 20.0], [10.0, 20.0]])
DIAMOND = np.array([[60.0, 50.0], [50.0, 60.0], [40.0, 50.0], [50.0, 40.0]])


def test_obstacle_is_reported_once_at_the_sensing_range():
    sensor = ObstacleSensor([SQUARE], 5.0, roi=ROI)
    reports = []
    for x in np.arange(0.0, 30.0, 0.25):
        reports.append((x, sensor.update(np.array([[x, 15.0], [x, 90.0]]))))
    found = [(x, report) for x, report in reports if report]
    assert found == [(5.0, [(0, 0)])]               # distance 10 - x reaches 5 at x = 5
    assert sensor.known.tolist() == [True]


def test_sensing_uses_the_polygon_not_its_bounding_box():
    corner_gap = (58.0 + 58.0 - 110.0) / math.sqrt(2.0)  # to the edge x + y = 110
    sensor = ObstacleSensor([DIAMOND], corner_gap - 0.1)
    assert sensor.update(np.array([[58.0, 58.0]])) == []
    sensor = ObstacleSensor([DIAMOND], corner_gap + 0.1)
    assert sensor.update(np.array([[58.0, 58.0]])) == [(0, 0)]


def test_the_closest_auv_is_credited_and_several_obstacles_come_sorted():
    sensor = ObstacleSensor([SQUARE, DIAMOND], 8.0, roi=ROI)
    positions = np.array([[90.0, 90.0], [27.0, 15.0], [15.0, 25.0], [50.0, 66.0], [0.0, 95.0]])
    assert sensor.update(positions) == [(0, 2), (1, 3)]
    assert sensor.update(positions) == []
    assert sensor.update(positions[::-1]) == []


def test_an_auv_inside_an_obstacle_senses_it_and_none_is_a_no_op():
    sensor = ObstacleSensor([SQUARE], 1.0)
    assert sensor.update(np.zeros((0, 2))) == []
    assert sensor.update(np.array([[15.0, 15.0]])) == [(0, 0)]


def test_the_paper_obstacles_are_sensed_within_10_km():
    scenario = load_scenario(default_scenario_path())
    sensor = ObstacleSensor.from_scenario(scenario)
    initial = np.asarray(scenario.settings.fleet.initial_positions_m, dtype=float)
    assert sensor.update(initial) == []              # the start line is > 10 km from all five
    assert sensor.update(np.array([[24000.0, 18500.0]])) == [(0, 0)]   # 9.5 km south of B_1


def test_obstacle_collision_once_per_onset_with_the_auv_radius():
    monitor = CollisionMonitor([SQUARE], ROI, collision_distance_m=1.0, auv_radius_m=2.0)
    active = np.ones(1, dtype=bool)
    track = [7.0, 7.5, 8.1, 9.0, 12.0, 15.0, 9.0, 7.0, 8.5, 7.0]   # x at y = 15
    events = [monitor.check(np.array([[x, 15.0]]), active) for x in track]
    assert [len(e) for e in events] == [0, 0, 1, 0, 0, 0, 0, 0, 1, 0]
    assert events[2] == [CollisionEvent(kind=OBSTACLE, auv=0, other=0, distance_m=pytest.approx(
        1.9))]
    assert events[8][0].distance_m == pytest.approx(1.5)


def test_auv_pair_collision_once_per_onset():
    monitor = CollisionMonitor([], ROI, collision_distance_m=3.0, auv_radius_m=0.5)
    active = np.ones(3, dtype=bool)
    gaps = [10.0, 4.0, 2.9, 1.0, 2.0, 3.5, 2.5]
    events = [monitor.check(np.array([[50.0, 50.0], [80.0, 80.0], [50.0 + gap, 50.0]]), active)
              for gap in gaps]
    assert [len(e) for e in events] == [0, 0, 1, 0, 0, 0, 1]
    assert events[2] == [CollisionEvent(kind=AUV, auv=0, other=2,
                                        distance_m=pytest.approx(2.9))]


def test_leaving_the_roi_once_per_onset():
    monitor = CollisionMonitor([], ROI, collision_distance_m=1.0, auv_radius_m=0.5)
    active = np.ones(2, dtype=bool)
    xs = [99.0, 100.0, 101.0, 103.0, 99.0, 100.5]
    events = [monitor.check(np.array([[50.0, 50.0], [x, 40.0]]), active) for x in xs]
    assert [len(e) for e in events] == [0, 0, 1, 0, 0, 1]
    assert events[2] == [CollisionEvent(kind=BOUNDARY, auv=1, other=-1,
                                        distance_m=pytest.approx(1.0))]
    corner = monitor.check(np.array([[-3.0, -4.0], [50.0, 50.0]]), active)
    assert corner == [CollisionEvent(kind=BOUNDARY, auv=0, other=-1,
                                     distance_m=pytest.approx(5.0))]


def test_inactive_auvs_are_not_checked():
    monitor = CollisionMonitor([SQUARE], ROI, collision_distance_m=3.0, auv_radius_m=1.0)
    positions = np.array([[15.0, 15.0], [15.5, 15.0], [150.0, 50.0]])
    assert monitor.check(positions, np.zeros(3, dtype=bool)) == []
    events = monitor.check(positions, np.array([True, False, True]))
    assert sorted((e.kind, e.auv, e.other) for e in events) == [(BOUNDARY, 2, -1),
                                                                (OBSTACLE, 0, 0)]


def test_events_are_frozen():
    event = CollisionEvent(kind=AUV, auv=0, other=1, distance_m=1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        event.auv = 3


def test_the_paper_monitor_loads_and_sees_the_start_line_clear():
    scenario = load_scenario(default_scenario_path())
    monitor = CollisionMonitor.from_scenario(scenario)
    initial = np.asarray(scenario.settings.fleet.initial_positions_m, dtype=float)
    assert monitor.check(initial, np.ones(len(initial), dtype=bool)) == []
    assert monitor.collision_distance_m == 100.0 and monitor.auv_radius_m == 50.0


@pytest.mark.parametrize(('polygon', 'message'), [
    (SQUARE[:2], r'polygons\[1\]: expected at least 3'),
    (np.array([[0.0, 0.0], [10.0, 0.0], [2.0, 2.0], [0.0, 10.0]]), r'polygons\[1\]: not convex'),
    (SQUARE[::-1], r'polygons\[1\]: degenerate or clockwise'),
    (np.array([[0.0, 0.0], [10.0, 0.0], [np.nan, 5.0]]), r'polygons\[1\]: contains NaN'),
    (SQUARE + 85.0, r'polygons\[1\]: vertices outside the ROI'),
])
def test_bad_polygons_are_refused(polygon, message):
    with pytest.raises(ValueError, match=message):
        CollisionMonitor([DIAMOND, polygon], ROI, collision_distance_m=1.0, auv_radius_m=1.0)
    with pytest.raises(ValueError, match=message):
        ObstacleSensor([DIAMOND, polygon], 5.0, roi=ROI)


def test_bad_ranges_are_refused():
    with pytest.raises(ValueError, match=r'sensing_range_m: must be finite and > 0'):
        ObstacleSensor([SQUARE], 0.0)
    with pytest.raises(ValueError, match=r'collision_distance_m: must be finite and >= 0'):
        CollisionMonitor([SQUARE], ROI, collision_distance_m=-1.0, auv_radius_m=1.0)
    with pytest.raises(ValueError, match=r'auv_radius_m: must be finite and >= 0'):
        CollisionMonitor([SQUARE], ROI, collision_distance_m=1.0, auv_radius_m=float('inf'))
    with pytest.raises(ValueError, match=r'positions: expected \(n, 2\)'):
        ObstacleSensor([SQUARE], 1.0).update(np.zeros(4))
