"""Vehicle core: SOG/COG PIDs track through currents, eq. 3 energy, limits, bad input refused."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml

from pdf_planner.core.scenario import (ScenarioError, default_scenario_path, load_scenario,
                                       scenario_from_mapping)
from pdf_planner.core.scenario.settings import VehicleSettings
from pdf_planner.core.vehicle.dynamics import FleetDynamics, VehicleParameters, wrap_angle

PARAMS = VehicleParameters.from_scenario(load_scenario(default_scenario_path()))
SPEED_MPS = 2.0


def fleet_of(count: int, *, headings=None, params=PARAMS, energy_weight=1.0) -> FleetDynamics:
    headings = np.zeros(count) if headings is None else np.asarray(headings, dtype=float)
    return FleetDynamics(params=params, positions_m=np.zeros((count, 2)), headings_rad=headings,
                         energy_weight=energy_weight)


def fly(fleet: FleetDynamics, *, seconds: int, course, current, speed=SPEED_MPS, dt_s=1.0,
        active=None) -> dict[str, np.ndarray]:
    """Step the fleet with constant commands; record the state after every step."""
    n = fleet.count
    course = np.broadcast_to(np.asarray(course, dtype=float), (n,))
    speed = np.broadcast_to(np.asarray(speed, dtype=float), (n,))
    current = np.broadcast_to(np.asarray(current, dtype=float), (n, 2))
    active = np.ones(n, dtype=bool) if active is None else np.asarray(active)
    names = ('positions_m', 'headings_rad', 'body_velocity_mps', 'ground_velocity_mps',
             'thrust_n', 'rudder_rad', 'energy')
    log: dict[str, list] = {name: [] for name in names}
    for _ in range(int(round(seconds / dt_s))):
        fleet.step(course_cmd_rad=course, speed_cmd_mps=speed, current_mps=current, dt_s=dt_s,
                   active=active)
        for name in names:
            log[name].append(getattr(fleet, name))
    return {name: np.array(values) for name, values in log.items()}


def sog(log) -> np.ndarray:
    return np.hypot(log['ground_velocity_mps'][..., 0], log['ground_velocity_mps'][..., 1])


def cog(log) -> np.ndarray:
    return np.arctan2(log['ground_velocity_mps'][..., 1], log['ground_velocity_mps'][..., 0])


def settling_time_s(values: np.ndarray, target: float, tolerance: float, dt_s=1.0) -> float:
    """Time after which |values - target| stays within tolerance (angles wrapped)."""
    outside = np.flatnonzero(np.abs(wrap_angle(values - target)) > tolerance)
    return 0.0 if len(outside) == 0 else (outside[-1] + 1) * dt_s


def test_paper_vehicle_is_a_3_m_per_s_auv_with_4_substeps_or_fewer():
    assert 2.9 < PARAMS.max_speed_through_water_mps < 3.1
    assert PARAMS.max_speed_through_water_mps > SPEED_MPS + 0.5
    assert math.ceil(1.0 / PARAMS.max_substep_s) <= 4


@pytest.mark.parametrize('current', [(0.0, 0.0), (-0.3, 0.0), (-0.5, 0.0), (0.3, 0.0),
                                     (0.0, 0.3), (0.0, -0.5)])
def test_speed_over_ground_settles_to_2_mps_from_rest(current):
    log = fly(fleet_of(1), seconds=300, course=0.0, current=current)
    speed = sog(log)[:, 0]
    assert settling_time_s(speed, SPEED_MPS, 0.02 * SPEED_MPS) <= 30.0
    assert abs(speed[-1] - SPEED_MPS) < 1e-3
    # Through the water the vehicle makes up the current: the velocity relative to the water is
    # the ground velocity minus the current.
    along_track = SPEED_MPS - current[0]
    assert np.hypot(*log['body_velocity_mps'][-1, 0]) == pytest.approx(
        math.hypot(along_track, current[1]), abs=2e-3)


def test_head_current_0p3_means_2p3_mps_through_the_water():
    log = fly(fleet_of(1), seconds=120, course=0.0, current=(-0.3, 0.0))
    surge, sway = log['body_velocity_mps'][-1, 0]
    assert surge == pytest.approx(2.3, abs=2e-3)
    assert abs(sway) < 1e-3


@pytest.mark.parametrize(('start', 'command'), [
    (0.0, 1.5),
    (0.0, -2.0),
    (3.0, -3.0),            # across the +-pi wrap: the short way is +0.28 rad
    (-3.1, 3.1),            # across the wrap the other way
    (2.0, math.pi),
])
def test_course_over_ground_converges_to_the_command(start, command):
    log = fly(fleet_of(1, headings=[start]), seconds=300, course=command, current=(0.1, 0.2))
    course = cog(log)[:, 0]
    assert settling_time_s(course, command, 0.02) <= 30.0
    # The small integral action leaves a slow tail of under a degree after the turn.
    assert abs(wrap_angle(course[60] - command)) < 0.015
    assert abs(wrap_angle(course[-1] - command)) < 2e-3


def test_turn_across_the_wrap_takes_the_short_way():
    log = fly(fleet_of(1, headings=[3.0]), seconds=60, course=-3.0, current=(0.0, 0.0))
    headings = log['headings_rad'][:, 0]
    # A turn the long way round would pass through heading 0.
    assert np.all(np.abs(headings) > 2.5)


def params_with_turn_rate(deg_s) -> VehicleParameters:
    raw = paper_raw()
    raw['vehicle']['max_turn_rate_deg_s'] = deg_s
    return VehicleParameters.from_scenario(scenario_from_mapping(raw))


def yaw_rates(fleet: FleetDynamics, *, seconds: int, course, current, speed=SPEED_MPS):
    """Yaw rate after every sub-step's step of 1 s, and the headings, of a 1-AUV fleet."""
    rates, headings = [], []
    for _ in range(seconds):
        fleet.step(course_cmd_rad=np.array([course]), speed_cmd_mps=np.array([speed]),
                   current_mps=np.array([current]), dt_s=1.0, active=np.ones(1, dtype=bool))
        rates.append(fleet.yaw_rate_radps[0])
        headings.append(fleet.headings_rad[0])
    return np.array(rates), np.array(headings)


@pytest.mark.parametrize(('limit_deg_s', 'speed', 'current'), [
    (5.0, SPEED_MPS, (0.0, 0.0)), (5.0, SPEED_MPS, (0.3, -0.2)), (5.0, 1.0, (0.0, 0.0)),
    (10.0, SPEED_MPS, (-0.3, 0.0))])
def test_a_reversal_turns_at_the_turn_rate_limit_and_no_faster(limit_deg_s, speed, current):
    fleet = fleet_of(1, params=params_with_turn_rate(limit_deg_s))
    yaw_rates(fleet, seconds=120, course=0.0, current=current, speed=speed)
    start = fleet.headings_rad[0]
    rates, headings = yaw_rates(fleet, seconds=200, course=math.pi - 0.05, current=current,
                                speed=speed)
    limit = math.radians(limit_deg_s)
    assert np.abs(rates).max() <= limit * (1.0 + 1e-9)
    assert np.abs(rates).max() > 0.99 * limit            # and it does turn that fast
    turn = abs(wrap_angle(headings[-1] - start))
    assert turn > 2.5
    turned = np.flatnonzero(np.abs(wrap_angle(headings - headings[-1])) < 0.05)[0] + 1
    assert turned >= (turn - 0.05) / limit              # no quicker than the limit allows
    assert turned <= turn / limit + 20.0
    assert abs(wrap_angle(cog(fly(fleet, seconds=60, course=math.pi - 0.05, current=current,
                                  speed=speed))[-1, 0] - (math.pi - 0.05))) < 2e-3


def test_without_a_turn_rate_limit_the_rudder_alone_bounds_the_turn():
    unlimited = params_with_turn_rate(None)
    assert unlimited.max_turn_rate_radps is None
    fleet = fleet_of(1, params=unlimited)
    yaw_rates(fleet, seconds=120, course=0.0, current=(0.0, 0.0))
    rates, _ = yaw_rates(fleet, seconds=60, course=math.pi - 0.05, current=(0.0, 0.0))
    assert np.abs(rates).max() > math.radians(15.0)     # the hard-over turn of the rudder limit
    assert PARAMS.max_turn_rate_radps == pytest.approx(math.radians(5.0))


def test_crab_angle_in_a_cross_current():
    cross = 0.4
    log = fly(fleet_of(1), seconds=400, course=0.0, current=(0.0, cross))
    assert abs(cog(log)[-1, 0]) < 2e-3
    heading = log['headings_rad'][-1, 0]
    # Straight steady flight, no sway: surge * (cos psi, sin psi) + (0, cross) = (2, 0).
    assert heading == pytest.approx(-math.atan2(cross, SPEED_MPS), abs=2e-3)
    assert log['body_velocity_mps'][-1, 0, 0] == pytest.approx(math.hypot(SPEED_MPS, cross),
                                                               abs=2e-3)
    assert log['positions_m'][-1, 0, 1] == pytest.approx(log['positions_m'][300, 0, 1], abs=0.5)


def test_energy_is_eq_3_recomputed_from_the_recorded_states():
    current = np.array([[-0.3, 0.1], [0.2, -0.4]])
    dt = PARAMS.max_substep_s                      # one sub-step per call: states are exact
    weight = 0.7
    fleet = fleet_of(2, headings=[0.5, -2.0], energy_weight=weight)
    log = fly(fleet, seconds=80, course=[2.0, 1.0], current=current, dt_s=dt)
    relative = log['ground_velocity_mps'] - current[None]
    expected = weight * np.sum(np.sum(relative ** 2, axis=2) * dt, axis=0)
    np.testing.assert_allclose(fleet.energy, expected, rtol=1e-9)
    displacement = np.sum(log['ground_velocity_mps'] * dt, axis=0)
    np.testing.assert_allclose(fleet.positions_m, displacement, atol=1e-9)


def test_energy_at_the_mission_step_matches_eq_3_sampled_each_second():
    current = np.array([-0.3, 0.1])
    fleet = fleet_of(1, energy_weight=1.0)
    log = fly(fleet, seconds=600, course=1.0, current=current)
    relative = log['ground_velocity_mps'][:, 0] - current
    expected = np.sum(np.sum(relative ** 2, axis=1) * 1.0)
    assert fleet.energy[0] == pytest.approx(expected, rel=5e-3)


def test_energy_scales_with_w_e_and_grows_with_the_head_current():
    def energy(head_mps, weight=1.0):
        fleet = fleet_of(1, energy_weight=weight)
        fly(fleet, seconds=300, course=0.0, current=(-head_mps, 0.0))
        return fleet.energy[0]

    energies = [energy(head) for head in (-0.3, 0.0, 0.2, 0.4, 0.5)]
    assert np.all(np.diff(energies) > 0.0)
    assert energy(0.2, weight=3.0) == pytest.approx(3.0 * energies[2], rel=1e-12)


def test_thrust_and_rudder_limits_hold_and_are_reached():
    fleet = fleet_of(3, headings=[0.0, 0.0, 0.0])
    log = fly(fleet, seconds=120, course=[math.pi - 0.1, -2.0, 0.0], current=(-0.5, 0.2),
              speed=[SPEED_MPS, SPEED_MPS, 3.5])
    thrust, rudder = log['thrust_n'], log['rudder_rad']
    assert thrust.max() <= PARAMS.thrust_max_n
    assert thrust.min() >= -PARAMS.thrust_reverse_max_n
    assert np.abs(rudder).max() <= PARAMS.rudder_max_rad
    assert thrust[0].max() == PARAMS.thrust_max_n            # full thrust from rest
    assert np.abs(rudder[:5, :2]).max() == PARAMS.rudder_max_rad   # hard over for the turns
    # 3.5 m/s over ground against 0.5 m/s is out of reach: full thrust, top speed, no more.
    assert thrust[-1, 2] == PARAMS.thrust_max_n
    assert log['body_velocity_mps'][-1, 2, 0] == pytest.approx(
        PARAMS.max_speed_through_water_mps, abs=1e-3)


def test_unreachable_command_does_not_wind_up_the_speed_integrator():
    fleet = fleet_of(1)
    fly(fleet, seconds=200, course=0.0, current=(-0.5, 0.0), speed=3.5)
    log = fly(fleet, seconds=40, course=0.0, current=(-0.5, 0.0), speed=SPEED_MPS)
    # Without anti-windup the thrust would stay saturated for minutes after the command drops.
    assert settling_time_s(sog(log)[:, 0], SPEED_MPS, 0.04) <= 30.0


def test_inactive_auvs_stay_put():
    fleet = fleet_of(3, headings=[0.0, 1.0, 2.0])
    fly(fleet, seconds=20, course=[0.5, 0.5, 0.5], current=(0.2, 0.1))
    before = {name: getattr(fleet, name) for name in
              ('positions_m', 'headings_rad', 'body_velocity_mps', 'yaw_rate_radps', 'energy')}
    log = fly(fleet, seconds=30, course=[0.5, -1.0, 0.5], current=(0.2, 0.1),
              active=[True, False, True])
    for name, value in before.items():
        np.testing.assert_array_equal(getattr(fleet, name)[1], value[1], err_msg=name)
    assert np.all(np.hypot(*(log['positions_m'][-1] - before['positions_m'])[[0, 2]].T) > 50.0)
    fly(fleet, seconds=5, course=[0.5, -1.0, 0.5], current=(0.2, 0.1))
    assert np.hypot(*(fleet.positions_m[1] - before['positions_m'][1])) > 1.0


def test_fleet_members_are_independent_and_the_model_is_deterministic():
    headings, courses = [0.3, -2.0, 2.9], [1.0, 2.5, -2.9]
    currents = np.array([[0.1, -0.2], [-0.4, 0.0], [0.0, 0.35]])
    together = fleet_of(3, headings=headings)
    fly(together, seconds=60, course=courses, current=currents)
    again = fleet_of(3, headings=headings)
    fly(again, seconds=60, course=courses, current=currents)
    np.testing.assert_array_equal(together.positions_m, again.positions_m)
    for j in range(3):
        alone = fleet_of(1, headings=[headings[j]])
        fly(alone, seconds=60, course=courses[j], current=currents[j])
        np.testing.assert_allclose(alone.positions_m[0], together.positions_m[j], atol=1e-9)
        assert alone.energy[0] == pytest.approx(together.energy[j], rel=1e-12)


def test_substep_count_follows_dt_and_max_substep():
    fine = dataclasses.replace(PARAMS, max_substep_s=0.05)
    coarse, reference = fleet_of(1), fleet_of(1, params=fine)
    fly(coarse, seconds=300, course=1.0, current=(0.2, -0.3))
    fly(reference, seconds=300, course=1.0, current=(0.2, -0.3))
    # The 2 Hz sub-steps stay within metres of a 20 Hz reference over 600 m.
    assert np.hypot(*(coarse.positions_m - reference.positions_m)[0]) < 5.0
    assert np.hypot(*reference.positions_m[0]) > 580.0


def paper_raw() -> dict:
    return yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))


@pytest.mark.parametrize(('section', 'key', 'value', 'message'), [
    ('vehicle', 'mass_kg', -30.0, r'vehicle\.mass_kg: must be > 0'),
    ('vehicle', 'added_mass_sway_kg', 0.0, r'vehicle\.added_mass_sway_kg: must be > 0'),
    ('vehicle', 'thrust_max_n', 'lots', r'vehicle\.thrust_max_n: expected a number'),
    ('vehicle', 'rudder_max_deg', 95.0, r'vehicle\.rudder_max_deg: must be < 90'),
    ('vehicle', 'damping_sway_linear_nspm', -1.0,
     r'vehicle\.damping_sway_linear_nspm: must be >= 0'),
    ('vehicle', 'course_kp', float('nan'), r'vehicle\.course_kp: must be finite'),
    ('vehicle', 'max_substep_s', 0.0, r'vehicle\.max_substep_s: must be > 0'),
    ('vehicle', 'max_turn_rate_deg_s', 0.0, r'vehicle\.max_turn_rate_deg_s: must be > 0'),
    ('vehicle', 'max_turn_rate_deg_s', 'slow', r'vehicle\.max_turn_rate_deg_s: expected a num'),
    ('fleet', 'speed_mps', 3.5, r'fleet\.speed_mps: 3\.5 m/s is not below .* 3\.00\d m/s'),
])
def test_bad_vehicle_parameters_are_refused_by_field(section, key, value, message):
    raw = paper_raw()
    raw[section][key] = value
    with pytest.raises(ScenarioError, match=message):
        VehicleParameters.from_scenario(scenario_from_mapping(raw))


def test_missing_vehicle_fields_take_the_settings_default_and_unknown_ones_are_named():
    raw = paper_raw()
    raw['vehicle']['course_kd_s'] = 0.75
    assert VehicleParameters.from_scenario(scenario_from_mapping(raw)).course_kd_s == 0.75
    del raw['vehicle']['course_kd_s']
    assert VehicleParameters.from_scenario(scenario_from_mapping(raw)).course_kd_s == \
        VehicleSettings().course_kd_s
    raw['vehicle']['course_kd'] = 0.75
    with pytest.raises(ScenarioError, match=r"vehicle\.course_kd: unknown field; did you mean "
                                            r"'course_kd_s'"):
        scenario_from_mapping(raw)
    raw = paper_raw()
    raw['vehicle']['max_turn_rate_deg_s'] = None                      # the rudder limit alone
    assert VehicleParameters.from_scenario(scenario_from_mapping(raw)).max_turn_rate_radps is None
    raw = paper_raw()
    raw['vehicle']['damping_surge_linear_nspm'] = 0.0
    raw['vehicle']['damping_surge_quadratic_kgpm'] = 0.0
    with pytest.raises(ScenarioError, match=r'vehicle\.damping_surge_linear_nspm: surge needs'):
        VehicleParameters.from_scenario(scenario_from_mapping(raw))


def test_bad_fleet_inputs_are_refused():
    with pytest.raises(ValueError, match=r'positions_m: expected finite \(n, 2\)'):
        FleetDynamics(params=PARAMS, positions_m=np.zeros((3, 3)), headings_rad=np.zeros(3),
                      energy_weight=1.0)
    with pytest.raises(ValueError, match=r'headings_rad: expected 2 finite headings'):
        FleetDynamics(params=PARAMS, positions_m=np.zeros((2, 2)), headings_rad=np.zeros(3),
                      energy_weight=1.0)
    with pytest.raises(ValueError, match=r'energy_weight: must be finite and >= 0'):
        fleet_of(1, energy_weight=-1.0)
    with pytest.raises(ValueError, match=r'dt_s: must be finite and > 0'):
        fleet_of(1).step(course_cmd_rad=np.zeros(1), speed_cmd_mps=np.ones(1),
                         current_mps=np.zeros((1, 2)), dt_s=0.0, active=np.ones(1, bool))


def test_the_state_fields_of_a_step_are_the_properties_by_column_and_new_arrays():
    fleet = fleet_of(3, headings=[0.0, 3.0, -3.1])
    fly(fleet, seconds=20, course=[1.0, -2.0, 3.1], current=(0.2, -0.1))
    fields = fleet.state_fields()
    expected = [*fleet.positions_m.T, *fleet.ground_velocity_mps.T, *fleet.body_velocity_mps.T,
                fleet.headings_rad, fleet.yaw_rate_radps, fleet.energy]
    assert len(fields) == len(expected) == 9
    for field, values in zip(fields, expected):
        assert field.flags.c_contiguous      # as the compiled fleet split takes it
        np.testing.assert_array_equal(field, values)
    before = [field.copy() for field in fields]
    fly(fleet, seconds=1, course=0.0, current=(0.2, -0.1))
    for field, values in zip(fields, before):
        np.testing.assert_array_equal(field, values)    # kept: the next step changes none
