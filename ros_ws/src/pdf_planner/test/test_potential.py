"""Tests of the eq.-21 potential: gradients vs finite differences and the behaviours they give."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pdf_planner.core.geometry.polygons import ConvexPolygons, validate_convex_polygon
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.planning.potential import (PeerIndex, PlannerParams, PotentialField,
                                                 repulsive_potential)
from pdf_planner.core.scenario import (Roi, ScenarioError, default_scenario_path, load_scenario,
                                       scenario_from_mapping)

ROI = Roi(length_x_m=90000.0, length_y_m=82510.0)
NOBODY = PeerIndex(np.zeros((0, 2)))
KM = 1000.0


def params(**changes) -> PlannerParams:
    base = PlannerParams(attraction_weight=1.0, energy_weight=1.0, repulsion_gain=200.0,
                         auv_influence_m=10000.0, obstacle_influence_m=5000.0,
                         auv_radius_m=50.0, fov_radius_m=5000.0, speed_mps=2.0)
    return dataclasses.replace(base, **changes)


def square(x_km: float, y_km: float, side_km: float) -> np.ndarray:
    x, y, s = x_km * KM, y_km * KM, side_km * KM
    return np.array([[x, y], [x + s, y], [x + s, y + s], [x, y + s]])


def mixture(means_km, sigma_km=6.0, weights=None) -> GaussianMixture:
    means = np.asarray(means_km, dtype=float) * KM
    count = len(means)
    return GaussianMixture(means=means, covariances=np.tile(np.eye(2) * (sigma_km * KM) ** 2,
                                                            (count, 1, 1)),
                           weights=np.full(count, 1.0 / count) if weights is None else weights,
                           roi=ROI)


def numeric_gradient(function, point: np.ndarray, step_m: float = 0.5) -> np.ndarray:
    return np.array([(function(point + step_m * e) - function(point - step_m * e)) / (2 * step_m)
                     for e in np.eye(2)])


def field_with(**changes) -> PotentialField:
    field = PotentialField(params(**changes), ROI)
    field.set_mixture(mixture([[30.0, 40.0], [60.0, 45.0]], weights=np.array([0.6, 0.4])))
    field.set_obstacles([square(40.0, 20.0, 4.0)])
    return field


@pytest.mark.parametrize('cutout', ['hard', 'smooth'])
def test_attraction_gradient_matches_finite_differences(cutout):
    field = field_with(cutout=cutout)
    previous = PeerIndex(np.array([[30000.0, 47000.0], [24000.0, 36000.0]]))
    point = np.array([33000.0, 38500.0])  # 8.7 and 9.2 km from the peers: in the smooth ramp
    value, gradient = field.attraction(point, previous)
    numeric = numeric_gradient(lambda p: field.attraction(p, previous)[0], point)
    assert value < 0.0
    np.testing.assert_allclose(gradient, numeric, rtol=1e-5, atol=1e-12)
    if cutout == 'smooth':
        bare = PotentialField(field.params, ROI)
        bare.set_mixture(field.mixture)
        assert not np.allclose(gradient, bare.attraction(point, NOBODY)[1], rtol=1e-3)


def test_obstacle_and_boundary_gradient_matches_finite_differences():
    field = field_with()
    for point in (np.array([38000.0, 21000.0]),    # 2 km west of the square
                  np.array([45500.0, 25500.0]),    # off its north-east corner
                  np.array([3000.0, 79000.0])):    # near the north-west corner of the ROI
        value, gradient = field.obstacle(point)
        assert value > 0.0
        np.testing.assert_allclose(gradient, numeric_gradient(lambda p: field.obstacle(p)[0],
                                                              point), rtol=1e-5)


def test_repulsion_gradient_matches_finite_differences():
    field = field_with()
    peers = PeerIndex(np.array([[50000.0, 50000.0], [57000.0, 52000.0], [80000.0, 10000.0]]))
    point = np.array([52000.0, 55000.0])
    value, gradient = field.repulsion(point, peers)
    assert value > 0.0
    np.testing.assert_allclose(gradient, numeric_gradient(lambda p: field.repulsion(p, peers)[0],
                                                          point), rtol=1e-6)


def test_flow_gradient_is_the_gradient_of_w_e_phi():
    """v = -grad phi for phi = a x^2 + b x y (m^2/s); w_E phi~ = w_E phi / (V r)."""
    field = field_with(energy_weight=3.0)
    a, b = 2e-6, -1e-6

    def phi(p):
        return a * p[0] ** 2 + b * p[0] * p[1]

    point = np.array([20000.0, 30000.0])
    current = -numeric_gradient(phi, point)
    scaled = numeric_gradient(lambda p: 3.0 * phi(p) / (2.0 * 5000.0), point)
    np.testing.assert_allclose(field.flow_gradient(current), scaled, rtol=1e-9)


def test_total_gradient_is_the_sum_and_heading_is_its_descent():
    field = field_with()
    peers = PeerIndex(np.array([[36000.0, 20000.0]]))
    terms = field.evaluate(np.array([38500.0, 22000.0]), peers=peers, previous_peers=peers,
                           current_mps=np.array([0.3, -0.1]))
    total = (terms.attraction_gradient + terms.obstacle_gradient + terms.repulsion_gradient
             + terms.flow_gradient)
    np.testing.assert_allclose(terms.gradient, total)
    heading = np.array([math.cos(terms.heading_rad), math.sin(terms.heading_rad)])
    np.testing.assert_allclose(heading, -total / np.linalg.norm(total))


@pytest.mark.parametrize('attraction', ['paper', 'log_density', 'goals'])
def test_evaluate_equals_the_term_by_term_methods_bit_for_bit(attraction):
    """The compiled evaluate gives exactly the terms of the separate methods and their sum in
    the order attraction, obstacle, repulsion, flow (the trajectories must not change)."""
    field = field_with(attraction=attraction)
    field.set_goal(np.array([31000.0, 41000.0]))
    peers = PeerIndex(np.array([[36000.0, 20000.0], [45000.0, 26000.0]]))
    previous = PeerIndex(np.array([[35000.0, 21000.0], [44000.0, 27000.0]]))
    current = np.array([0.3, -0.1])
    for point in (np.array([38500.0, 22000.0]), np.array([45000.0, 25000.0]),
                  np.array([1000.0, 81000.0])):
        terms = field.evaluate(point, peers=peers, previous_peers=previous, current_mps=current)
        attraction_value, attraction_gradient = field.attraction(point, previous)
        obstacle_value, obstacle_gradient = field.obstacle(point)
        repulsion_value, repulsion_gradient = field.repulsion(point, peers)
        flow_gradient = field.flow_gradient(current)
        assert (terms.attraction, terms.obstacle, terms.repulsion) == (
            attraction_value, obstacle_value, repulsion_value)
        for got, expected in ((terms.attraction_gradient, attraction_gradient),
                              (terms.obstacle_gradient, obstacle_gradient),
                              (terms.repulsion_gradient, repulsion_gradient),
                              (terms.flow_gradient, flow_gradient),
                              (terms.gradient, attraction_gradient + obstacle_gradient
                               + repulsion_gradient + flow_gradient)):
            np.testing.assert_array_equal(got, expected)
        assert terms.heading_rad == math.atan2(-terms.gradient[1], -terms.gradient[0])


def test_heading_is_none_where_the_gradient_vanishes():
    field = PotentialField(params(energy_weight=0.0), Roi(length_x_m=40000.0,
                                                          length_y_m=40000.0))
    terms = field.evaluate(np.array([20000.0, 20000.0]), peers=NOBODY, previous_peers=NOBODY,
                           current_mps=np.zeros(2))
    assert not np.any(terms.gradient) and terms.heading_rad is None


def test_repulsive_potential_vanishes_at_the_influence_distance():
    value, slope = np.array([repulsive_potential(distance, 200.0, 5000.0)
                             for distance in (4999.0, 5000.0, 5001.0, 2000.0)]).T
    assert value[0] > 0.0 and value[1] == 0.0 and value[2] == 0.0
    assert slope[2] == 0.0 and slope[3] < slope[0] < 0.0
    assert value[3] == pytest.approx(0.5 * 200.0 * (1.0 / 2.0 - 1.0 / 5.0) ** 2)


def test_hard_cutout_zeroes_the_posterior_inside_other_fovs_only():
    field = field_with(cutout='hard')
    previous = PeerIndex(np.array([[30000.0, 40000.0]]))
    inside = field.attraction(np.array([33000.0, 40000.0]), previous)
    outside = field.attraction(np.array([36000.0, 40000.0]), previous)
    assert inside[0] == 0.0 and not np.any(inside[1])
    bare = field.attraction(np.array([36000.0, 40000.0]), NOBODY)
    assert outside[0] == bare[0] < 0.0
    np.testing.assert_allclose(outside[1], bare[1])


def test_smooth_cutout_ramps_from_the_fov_edge():
    field = field_with(cutout='smooth', cutout_smoothing_m=4000.0)
    previous = PeerIndex(np.array([[0.0, 0.0]]))
    values = [field.likelihood(np.array([d, 0.0]), previous)[0]
              for d in (4900.0, 5000.0, 7000.0, 8999.0, 9000.0, 12000.0)]
    assert values[0] == values[1] == 0.0
    assert 0.0 < values[2] < values[3] < 1.0
    assert values[4] == values[5] == 1.0
    assert values[2] == pytest.approx(0.5)


def test_no_attraction_with_zero_pdf_weight():
    field = field_with(attraction_weight=0.0)
    value, gradient = field.attraction(np.array([33000.0, 41000.0]), NOBODY)
    assert value == 0.0 and not np.any(gradient)


def fly(field: PotentialField, start_m, *, steps: int, step_m: float = 20.0) -> np.ndarray:
    """A kinematic point moving step_m per step along the eq.-22 heading; returns the track."""
    point = np.asarray(start_m, dtype=float)
    track = [point]
    for _ in range(steps):
        heading = field.evaluate(point, peers=NOBODY, previous_peers=NOBODY,
                                 current_mps=np.zeros(2)).heading_rad
        if heading is not None:   # exactly on a critical point: stay
            point = point + step_m * np.array([math.cos(heading), math.sin(heading)])
        track.append(point)
    return np.array(track)


def test_pdf_term_alone_climbs_to_the_nearest_mode():
    field = PotentialField(params(), ROI)
    modes_km = np.array([[30.0, 40.0], [60.0, 45.0]])
    field.set_mixture(mixture(modes_km))
    track = fly(field, [40000.0, 35000.0], steps=1000)
    assert np.linalg.norm(track[-1] - modes_km[0] * KM) < 60.0
    assert np.linalg.norm(track[0] - modes_km[0] * KM) < np.linalg.norm(
        track[0] - modes_km[1] * KM)
    density = field.mixture.density(track)
    assert np.all(np.diff(density[:400]) > 0.0)


def test_auv_next_to_an_obstacle_turns_away():
    field = PotentialField(params(), ROI)
    field.set_mixture(mixture([[60.0, 40.0]]))
    obstacle = square(43.0, 38.0, 4.0)
    field.set_obstacles([obstacle])
    start = np.array([39000.0, 40000.0])   # 4 km west of the square, the mode behind it
    terms = field.evaluate(start + [2500.0, 0.0], peers=NOBODY, previous_peers=NOBODY,
                           current_mps=np.zeros(2))
    assert math.cos(terms.heading_rad) < 0.0          # 1.5 km off: pushed back west
    track = fly(field, start + [2500.0, 300.0], steps=2000)
    polygons = ConvexPolygons([obstacle])
    clearance = [polygons.signed_distances(p)[0][0] for p in track]
    assert min(clearance) > 1000.0
    assert clearance[-1] > 4000.0                     # held off where the PDF pull balances
    without = PotentialField(params(repulsion_gain=0.0), ROI)
    without.set_mixture(field.mixture)
    assert fly(without, start + [2500.0, 300.0], steps=100)[-1][0] > 43000.0  # would hit it


def test_two_auvs_approaching_turn_apart():
    field = PotentialField(params(), ROI)
    field.set_mixture(mixture([[45.0, 40.0]], sigma_km=4.0))
    points = np.array([[36000.0, 40000.0], [54000.0, 40300.0]])
    previous = points.copy()
    separations = []
    for _ in range(1500):
        headings = []
        for j in range(2):
            other = points[1 - j:2 - j]
            terms = field.evaluate(points[j], peers=PeerIndex(other),
                                   previous_peers=PeerIndex(previous[1 - j:2 - j]),
                                   current_mps=np.zeros(2))
            headings.append(terms.heading_rad)
        previous = points.copy()
        points = points + 20.0 * np.array([[math.cos(h), math.sin(h)] for h in headings])
        separations.append(np.linalg.norm(points[0] - points[1]))
    assert min(separations) > 6000.0
    assert separations[-1] < 12000.0                  # both still near the shared mode
    # with no repulsion and the paper's hard cut-out they would meet on the mode
    alone = PotentialField(params(repulsion_gain=0.0, cutout='hard'), ROI)
    alone.set_mixture(field.mixture)
    a = fly(alone, [36000.0, 40000.0], steps=1500)[-1]
    b = fly(alone, [54000.0, 40300.0], steps=1500)[-1]
    assert np.linalg.norm(a - b) < 100.0


def test_the_terms_over_a_large_fleet_add_up_over_its_parts():
    rng = np.random.default_rng(4)
    angles = rng.uniform(0.0, 2.0 * math.pi, size=200)
    radii = rng.uniform(6000.0, 20000.0, size=200)
    point = np.array([45000.0, 45000.0])
    peers = point + radii[:, None] * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    field = PotentialField(params(), ROI)
    chunks = [PeerIndex(part) for part in np.array_split(peers, 4)]
    value, gradient = field.repulsion(point, PeerIndex(peers))
    assert value > 0.0 and np.any(gradient)
    assert value == pytest.approx(sum(field.repulsion(point, c)[0] for c in chunks), rel=1e-12)
    np.testing.assert_allclose(gradient, sum(field.repulsion(point, c)[1] for c in chunks),
                               rtol=1e-12)
    likelihood, likelihood_gradient = field.likelihood(point, PeerIndex(peers))
    assert 0.0 < likelihood < 1.0
    assert likelihood == pytest.approx(
        math.prod(field.likelihood(point, c)[0] for c in chunks), rel=1e-12)


def test_signed_distance_to_convex_polygons():
    polygons = ConvexPolygons([square(10.0, 10.0, 4.0)])
    distance, direction = polygons.signed_distances(np.array([9000.0, 12000.0]))
    assert distance[0] == pytest.approx(1000.0)
    np.testing.assert_allclose(direction[0], [-1.0, 0.0])
    distance, direction = polygons.signed_distances(np.array([11000.0, 12000.0]))
    assert distance[0] == pytest.approx(-1000.0)
    np.testing.assert_allclose(direction[0], [-1.0, 0.0])
    distance, _ = polygons.signed_distances(np.array([16000.0, 18000.0]))
    assert distance[0] == pytest.approx(math.hypot(2000.0, 4000.0))
    assert len(polygons.signed_distances(np.array([40000.0, 40000.0]), within_m=5000.0)[0]) == 0


@pytest.mark.parametrize('vertices, message', [
    ([[0.0, 0.0], [1.0, 0.0]], 'at least 3'),
    ([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]], 'degenerate'),
    ([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, 0.0]], 'clockwise'),
    ([[0.0, 0.0], [4.0, 0.0], [1.0, 1.0], [0.0, 4.0]], 'not convex'),
    ([[0.0, 0.0], [1.0, float('nan')], [0.0, 1.0]], 'NaN'),
])
def test_bad_polygons_are_refused(vertices, message):
    with pytest.raises(ValueError, match=message):
        validate_convex_polygon(np.array(vertices), 'obstacle')


def test_params_from_the_paper_scenario_and_overrides():
    scenario = load_scenario(default_scenario_path())
    loaded = PlannerParams.from_scenario(scenario)
    assert loaded.repulsion_gain == 200.0
    assert loaded.auv_influence_m == 10000.0 and loaded.obstacle_influence_m == 5000.0
    assert loaded.fov_radius_m == 5000.0 and loaded.speed_mps == 2.0
    tuned = PlannerParams.from_scenario(scenario, attraction_weight=0.0, energy_weight=4.0)
    assert tuned.attraction_weight == 0.0 and tuned.energy_weight == 4.0


def test_bad_planner_section_names_the_field():
    raw = dict(load_scenario(default_scenario_path()).raw)
    raw['planner'] = dict(raw['planner'], repulsion_gain='lots')
    with pytest.raises(ScenarioError, match='planner.repulsion_gain'):
        PlannerParams.from_scenario(scenario_from_mapping(raw))
    raw['planner'] = dict(raw['planner'], repulsion_gain=200.0, cutout='fuzzy')
    with pytest.raises(ScenarioError, match='planner.cutout'):
        PlannerParams.from_scenario(scenario_from_mapping(raw))


def test_energy_weight_trades_the_pdf_for_energy():
    """Eq. 3 energy of a kinematic AUV at 2 m/s in a uniform current falls as w_E grows."""
    current = np.array([0.4, 0.0])
    mode = np.array([45000.0, 50000.0])
    results = []
    for energy_weight in (0.0, 3.0, 30.0):
        field = PotentialField(params(energy_weight=energy_weight), ROI)
        field.set_mixture(mixture([mode / KM], sigma_km=8.0))
        point, energy = np.array([45130.0, 30000.0]), 0.0
        for _ in range(1500):
            heading = field.evaluate(point, peers=NOBODY, previous_peers=NOBODY,
                                     current_mps=current).heading_rad
            velocity = 2.0 * np.array([math.cos(heading), math.sin(heading)])
            energy += float(np.sum((velocity - current) ** 2)) * 10.0
            point = point + 10.0 * velocity
        results.append((energy, np.linalg.norm(point - mode)))
    energies, misses = zip(*results)
    assert energies[0] > energies[1] > energies[2]
    assert misses[0] < 1000.0 < misses[2]


FAR_FROM_THE_MODE = np.array([8000.0, 20000.0])   # 70 km from the mode at (75, 55) km


def far_field(attraction: str, **changes) -> PotentialField:
    field = PotentialField(params(attraction=attraction, far_field_pull=2.0, **changes), ROI)
    field.set_mixture(mixture([[75.0, 55.0]], sigma_km=6.0))
    return field


def test_eq_15_vanishes_far_from_the_mode_and_the_far_fields_do_not():
    paper = far_field('paper').attraction(FAR_FROM_THE_MODE, NOBODY)[1]
    log_density = far_field('log_density').attraction(FAR_FROM_THE_MODE, NOBODY)[1]
    goals = far_field('goals')
    goals.set_goal(np.array([75000.0, 55000.0]))
    towards_goal = goals.attraction(FAR_FROM_THE_MODE, NOBODY)[1]
    assert np.linalg.norm(paper) < 1e-20
    towards = (np.array([75000.0, 55000.0]) - FAR_FROM_THE_MODE)
    towards /= np.linalg.norm(towards)
    for gradient in (log_density, towards_goal):     # w_f c per km, down the slope to the mode
        assert np.linalg.norm(gradient) == pytest.approx(2.0 / KM, rel=1e-9)
        assert -gradient @ towards / np.linalg.norm(gradient) == pytest.approx(1.0, abs=1e-9)


def test_the_far_fields_scale_with_w_f_and_vanish_with_it():
    for attraction in ('log_density', 'goals'):
        field = far_field(attraction, attraction_weight=0.5)
        field.set_goal(np.array([75000.0, 55000.0]))
        assert np.linalg.norm(field.attraction(FAR_FROM_THE_MODE, NOBODY)[1]) == pytest.approx(
            1.0 / KM, rel=1e-9)
        field = far_field(attraction, attraction_weight=0.0)
        field.set_goal(np.array([75000.0, 55000.0]))
        assert not np.any(field.attraction(FAR_FROM_THE_MODE, NOBODY)[1])


def test_near_the_mode_the_log_density_far_field_gives_way_to_eq_15():
    steep = np.array([69000.0, 55000.0])              # 1 sigma west: eq. 15 pulls at ~4 per km
    paper = far_field('paper').attraction(steep, NOBODY)[1]
    log_density = far_field('log_density').attraction(steep, NOBODY)[1]
    assert np.linalg.norm(paper) > 2.0 / KM
    np.testing.assert_array_equal(log_density, paper)


def test_the_log_density_far_field_pulls_nothing_inside_a_hard_cut_out():
    field = far_field('log_density', cutout='hard')
    peer = PeerIndex(FAR_FROM_THE_MODE[np.newaxis] + [2000.0, 0.0])
    assert not np.any(field.attraction(FAR_FROM_THE_MODE, peer)[1])


def test_the_goal_pull_is_the_gradient_of_its_conic_potential():
    field = far_field('goals', attraction_weight=1.0)
    goal = np.array([40000.0, 30000.0])
    field.set_goal(goal)
    for point in (goal + [300.0, -500.0], goal + [-7000.0, 2500.0]):   # inside, beyond arrival
        value, gradient = field.attraction(point, NOBODY)
        numeric = numeric_gradient(lambda p: field.attraction(p, NOBODY)[0], point)
        np.testing.assert_allclose(gradient, numeric, rtol=1e-5, atol=1e-12)
    assert np.linalg.norm(field.attraction(goal + [500.0, 0.0], NOBODY)[1]) == pytest.approx(
        0.5 * 2.0 / KM, rel=1e-3)                    # linear inside the 1 km arrival radius


def test_without_a_goal_the_goals_attraction_is_eq_15():
    point = np.array([60000.0, 50000.0])
    goals, paper = far_field('goals'), far_field('paper')
    np.testing.assert_array_equal(goals.attraction(point, NOBODY)[1],
                                  paper.attraction(point, NOBODY)[1])


def test_the_static_landscape_of_each_far_field_falls_towards_the_mode():
    xs = np.linspace(10000.0, 70000.0, 13)
    points = np.column_stack([xs, np.full_like(xs, 55000.0)])
    for attraction in ('log_density', 'goals'):
        field = far_field(attraction)
        field.set_goal(np.array([75000.0, 55000.0]))
        assert np.all(np.diff(field.static_values(points)) < 0.0)
    assert np.ptp(far_field('paper').static_values(points[:4])) < 1e-12   # eq. 15 is flat there


def test_attraction_mode_is_read_and_refused_with_its_name():
    raw = dict(load_scenario(default_scenario_path()).raw)
    assert PlannerParams.from_scenario(scenario_from_mapping(raw)).attraction == 'goals'
    raw['planner'] = dict(raw['planner'], attraction='magnet')
    with pytest.raises(ScenarioError, match='planner.attraction'):
        PlannerParams.from_scenario(scenario_from_mapping(raw))
    raw['planner'] = dict(raw['planner'], attraction='goals', far_field_pull=0.0)
    with pytest.raises(ScenarioError, match='planner.far_field_pull'):
        PlannerParams.from_scenario(scenario_from_mapping(raw))
