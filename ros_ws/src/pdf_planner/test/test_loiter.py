"""Station keeping: the loiter circle's vector field, its station point, and a planner that
loiters at a mode instead of circling it as tightly as it can turn."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pdf_planner.core.planning.local_minima import EscapeParams
from pdf_planner.core.planning.loiter import Loiter, LoiterParams, orbit_heading
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.planning.planner import AuvPlanner
from pdf_planner.core.planning.potential import PeerIndex, PlannerParams
from pdf_planner.core.scenario import Roi, ScenarioError
from pdf_planner.core.scenario.settings import build_section
from pdf_planner.core.vehicle.dynamics import wrap_angle

ROI = Roi(length_x_m=90000.0, length_y_m=82510.0)
KM = 1000.0
NOBODY = PeerIndex(np.zeros((0, 2)))
SPEED_MPS = 2.0


def test_loiter_section_defaults_and_refusals():
    def from_section(section):
        return build_section(LoiterParams, section, 'planner.loiter')

    assert from_section(None) == LoiterParams()
    assert from_section({'enabled': False, 'radius_m': 300.0}) == LoiterParams(
        enabled=False, radius_m=300.0)
    for section, message in [({'radius_m': 0.0}, r'planner\.loiter\.radius_m: must be > 0'),
                             ({'centre_speed_mps': 'slow'},
                              r'planner\.loiter\.centre_speed_mps: expected a number'),
                             ({'enabled': 'yes'}, r'planner\.loiter\.enabled: expected true'),
                             ({'radius_m': 800.0, 'exit_distance_m': 700.0},
                              r'planner\.loiter\.exit_distance_m: must exceed radius_m')]:
        with pytest.raises(ScenarioError, match=message):
            from_section(section)


def test_orbit_field_heads_in_from_afar_along_the_circle_on_it_and_out_inside():
    centre = np.array([10.0 * KM, 10.0 * KM])
    east_far = centre + [50.0 * KM, 0.0]
    # Far to the east: (nearly) west, toward the centre, bending north (counter-clockwise).
    far = orbit_heading(east_far, centre, radius_m=500.0, direction=1)
    assert abs(wrap_angle(far - math.pi)) < 0.02
    assert math.sin(far) > 0.0
    on = orbit_heading(centre + [500.0, 0.0], centre, radius_m=500.0, direction=1)
    assert on == pytest.approx(0.5 * math.pi)                     # north: counter-clockwise
    assert orbit_heading(centre + [500.0, 0.0], centre, radius_m=500.0,
                         direction=-1) == pytest.approx(-0.5 * math.pi)
    inside = orbit_heading(centre + [10.0, 0.0], centre, radius_m=500.0, direction=1)
    assert 0.0 < inside < 0.5 * math.pi                          # outward and round


def fly_loiter(loiter: Loiter, start_m, steps: int, *, gradient=(0.0, 0.0), step_s=1.0):
    point = np.asarray(start_m, dtype=float)
    track, headings = [point], []
    for step in range(steps):
        heading = loiter.heading(point, (step + 1) * step_s, np.asarray(gradient, float))
        if heading is None:
            break
        headings.append(heading)
        point = point + SPEED_MPS * step_s * np.array([math.cos(heading), math.sin(heading)])
        track.append(point)
    return np.array(track), np.array(headings)


def test_a_point_on_the_field_settles_on_the_circle_turning_at_v_over_r():
    loiter = Loiter(LoiterParams(radius_m=500.0))
    centre = np.array([20.0 * KM, 20.0 * KM])
    loiter.start(centre, centre + [30.0, 0.0], 0.5 * math.pi, 0.0)
    assert loiter.direction == 1
    track, headings = fly_loiter(loiter, centre + [30.0, 0.0], 3000)
    distances = np.hypot(*(track[1500:] - centre).T)
    assert np.abs(distances - 500.0).max() < 5.0
    turns = np.abs(wrap_angle(np.diff(headings[1500:])))
    assert turns.max() == pytest.approx(SPEED_MPS / 500.0, rel=0.05)
    assert np.degrees(np.abs(wrap_angle(np.diff(headings)))).max() < 90.0


def test_the_sense_of_turning_is_the_one_the_auv_already_goes_round_in():
    loiter = Loiter(LoiterParams())
    loiter.start([0.0, 0.0], [100.0, 0.0], -0.5 * math.pi, 0.0)     # heading south, east of it
    assert loiter.direction == -1


def test_the_station_point_moves_down_the_gradient_at_its_speed_and_an_auv_left_behind_exits():
    params = LoiterParams(radius_m=200.0, centre_speed_mps=0.5, exit_distance_m=1000.0)
    loiter = Loiter(params)
    loiter.start([0.0, 0.0], [200.0, 0.0], 0.5 * math.pi, 0.0)
    loiter.heading(np.array([200.0, 0.0]), 10.0, np.array([-3e-3, 0.0]))   # U falls to +x
    np.testing.assert_allclose(loiter.centre_m, [5.0, 0.0])
    assert loiter.heading(np.array([200.0, 0.0]), 20.0, np.zeros(2)) is not None
    np.testing.assert_allclose(loiter.centre_m, [5.0, 0.0])            # flat: it stays
    assert loiter.heading(np.array([-1500.0, 0.0]), 30.0, np.zeros(2)) is None
    assert not loiter.active
    with pytest.raises(ValueError, match='not loitering'):
        loiter.heading(np.zeros(2), 40.0, np.zeros(2))


def goal_planner(*, loiter: LoiterParams, max_course_change_rad=None) -> AuvPlanner:
    params = PlannerParams(attraction_weight=1.0, energy_weight=1.0, repulsion_gain=200.0,
                           auv_influence_m=10000.0, obstacle_influence_m=5000.0,
                           auv_radius_m=50.0, fov_radius_m=5000.0, speed_mps=SPEED_MPS,
                           attraction='goals', far_field_pull=2.0)
    auv = AuvPlanner(params, EscapeParams(), ROI, seed=7, auv_id=0, loiter=loiter,
                     max_course_change_rad=max_course_change_rad)
    auv.field.set_mixture(GaussianMixture(means=[[54.0 * KM, 40.0 * KM]],
                                          covariances=[np.eye(2) * (6.0 * KM) ** 2],
                                          weights=[1.0], roi=ROI))
    return auv


def fly_planner(auv: AuvPlanner, start_m, steps: int, *, step_s: float = 2.0):
    """A kinematic point at 2 m/s along the commanded course; track, courses, loitering."""
    point = np.asarray(start_m, dtype=float)
    track, courses, loitering = [point], [], []
    for step in range(steps):
        decision = auv.step(point, step * step_s, peers=NOBODY, previous_peers=NOBODY,
                            current_mps=np.zeros(2), steered_by_id=point[np.newaxis])
        courses.append(decision.heading_rad)
        loitering.append(decision.loitering)
        point = point + SPEED_MPS * step_s * np.array([math.cos(decision.heading_rad),
                                                       math.sin(decision.heading_rad)])
        track.append(point)
    return np.array(track), np.array(courses), np.array(loitering)


def test_on_station_the_planner_loiters_instead_of_reversing_at_every_pass():
    track, courses, loitering = fly_planner(goal_planner(loiter=LoiterParams(radius_m=500.0)),
                                            [44.0 * KM, 40.0 * KM], 6000)
    changes = np.degrees(np.abs(wrap_angle(np.diff(courses))))
    arrived = int(np.argmax(loitering))
    assert 0 < arrived < 3500                           # 10 km away at 4 m per step
    assert loitering[arrived:].all()
    assert changes.max() < 90.0
    # On the circle it turns by 4 m / 500 m per step, the goal within the circle's reach.
    assert np.degrees(np.abs(wrap_angle(np.diff(courses[-500:])))).max() < 1.0
    goal = np.array([54.0 * KM, 40.0 * KM])
    assert np.hypot(*(track[-1000:] - goal).T).max() < 1000.0
    # Eq. 22 alone reverses its course each time the AUV passes the goal.
    _, eq22, never = fly_planner(goal_planner(loiter=LoiterParams(enabled=False)),
                                 [44.0 * KM, 40.0 * KM], 6000)
    assert not never.any()
    assert np.count_nonzero(np.degrees(np.abs(wrap_angle(np.diff(eq22[-1000:])))) > 90.0) > 10


def test_the_course_change_limit_bounds_every_step_but_an_escape():
    auv = goal_planner(loiter=LoiterParams(enabled=False), max_course_change_rad=0.5 * math.pi)
    _, courses, _ = fly_planner(auv, [44.0 * KM, 40.0 * KM], 6000)
    changes = np.degrees(np.abs(wrap_angle(np.diff(courses))))
    assert changes.max() == pytest.approx(90.0)
    assert np.count_nonzero(changes > 89.0) > 10       # the reversals, cut to 90 deg


def test_planner_section_fields_reach_the_planner():
    from pdf_planner.core.scenario import default_scenario_path, load_scenario, \
        scenario_from_mapping
    raw = dict(load_scenario(default_scenario_path()).raw)
    raw['planner'] = {**raw['planner'], 'max_course_change_deg': 45.0,
                      'loiter': {**raw['planner']['loiter'], 'radius_m': 750.0}}
    auv = AuvPlanner.from_scenario(scenario_from_mapping(raw), auv_id=0)
    assert auv.max_course_change_rad == pytest.approx(math.radians(45.0))
    assert auv.loiter.params == dataclasses.replace(LoiterParams(), radius_m=750.0)
    raw['planner']['max_course_change_deg'] = 0.0
    with pytest.raises(ScenarioError, match=r'planner\.max_course_change_deg: must be > 0'):
        AuvPlanner.from_scenario(scenario_from_mapping(raw), auv_id=0)
