"""Online obstacle sensing and collision monitoring: right range, once per detection or onset."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from scipy.spatial import cKDTree

from pdf_planner.core.geometry.polygons import ConvexPolygons
from pdf_planner.core.scenario import Roi, default_scenario_path, load_scenario
from pdf_planner.core.vehicle.sensing import (AUV, BOUNDARY, OBSTACLE, CollisionEvent,
                                              CollisionMonitor, ObstacleSensor, _near_boxes,
                                              _near_pairs)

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


def test_an_active_mask_of_another_length_is_refused():
    monitor = CollisionMonitor([SQUARE], ROI, collision_distance_m=3.0, auv_radius_m=1.0)
    with pytest.raises(ValueError, match=r'active: expected shape \(3,\)'):
        monitor.check(np.zeros((3, 2)), np.ones(2, dtype=bool))


def test_events_are_frozen():
    event = CollisionEvent(kind=AUV, auv=0, other=1, distance_m=1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        event.auv = 3


def reference_found(positions, active, polygons, roi, collision_distance_m, auv_radius_m):
    """CollisionMonitor.check's conditions as plain numpy: every polygon, pair and AUV."""
    shapes = ConvexPolygons(polygons)
    indices = np.flatnonzero(active)
    points = positions[indices]
    found = {}
    for row, point in enumerate(points):
        if len(polygons):
            signed = shapes.signed_distances(point)[0]
            for obstacle in np.flatnonzero(signed < auv_radius_m):
                found[(OBSTACLE, int(indices[row]), int(obstacle))] = float(signed[obstacle])
    if len(points) > 1:
        for first, second in cKDTree(points).query_pairs(collision_distance_m):
            gap = float(np.hypot(*(points[first] - points[second])))
            if gap < collision_distance_m:
                found[(AUV, int(indices[min(first, second)]),
                       int(indices[max(first, second)]))] = gap
    limit = np.array([roi.length_x_m, roi.length_y_m])
    outside = np.maximum(np.maximum(-points, points - limit), 0.0)
    for row in np.flatnonzero(~roi.contains(points)):
        found[(BOUNDARY, int(indices[row]), -1)] = float(np.hypot(*outside[row]))
    return found


def test_the_screened_check_reports_exactly_what_the_plain_conditions_give():
    """Random walks through obstacles, the walls and each other: the same onsets and the same
    distances, bit for bit, as the conditions evaluated everywhere."""
    rng = np.random.default_rng(3)
    monitor = CollisionMonitor([SQUARE, DIAMOND], ROI, collision_distance_m=6.0,
                               auv_radius_m=2.0)
    positions = rng.uniform(-5.0, 105.0, size=(8, 2))
    ongoing = set()
    onsets = 0
    for _ in range(400):
        positions = positions + rng.normal(0.0, 3.0, size=positions.shape)
        positions = np.clip(positions, -10.0, 110.0)
        active = rng.uniform(size=len(positions)) < 0.9
        found = reference_found(positions, active, [SQUARE, DIAMOND], ROI, 6.0, 2.0)
        expected = [CollisionEvent(kind=kind, auv=auv, other=other, distance_m=distance)
                    for (kind, auv, other), distance in sorted(found.items())
                    if (kind, auv, other) not in ongoing]
        ongoing = set(found)
        events = monitor.check(positions, active)
        assert events == expected
        onsets += len(events)
    assert onsets > 50


def test_the_screens_pass_every_case_within_range_and_none_well_beyond():
    low, high = np.array([[10.0, 10.0]]), np.array([[20.0, 20.0]])
    every = np.ones(1, dtype=bool)
    one = np.ones(1, dtype=bool)
    for offset in (0.0, 3.0, 5.0, 5.0 * (1.0 + 1e-9)):
        assert _near_boxes(np.array([[20.0 + offset, 15.0]]), one, low, high, every, 5.0) == (
            offset <= 5.0 * (1.0 + 1e-9))
        corner = 20.0 + offset / math.sqrt(2.0)
        assert _near_boxes(np.array([[corner, corner]]), one, low, high, every, 5.0)
    assert not _near_boxes(np.array([[25.001, 15.0]]), one, low, high, every, 5.0)
    assert not _near_boxes(np.array([[15.0, 15.0]]), np.zeros(1, dtype=bool), low, high, every,
                           5.0)
    assert not _near_boxes(np.array([[15.0, 15.0]]), one, low, high, ~every, 5.0)
    pair = np.array([[0.0, 0.0], [3.0, 4.0]])
    assert _near_pairs(pair, np.ones(2, dtype=bool), 5.0)
    assert not _near_pairs(pair, np.ones(2, dtype=bool), 4.999)
    assert not _near_pairs(pair, np.array([True, False]), 5.0)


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
