"""Mission metrics on hand-built inputs with known answers."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pdf_planner.core.detection.coverage import TrackModel
from pdf_planner.core.evaluation.metrics import (TrackSet, density_self_distance, detection_counts,
                                                 detection_probability_by_time, energy_distance,
                                                 following, min_obstacle_distance,
                                                 min_pairwise_distance, mean_and_standard_error,
                                                 overlap_fraction, polygon_distances,
                                                 sample_tracks, static_detection, turn_statistics,
                                                 union_mass)
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.scenario import Roi

ROI = Roi(length_x_m=100000.0, length_y_m=100000.0)
RADIUS_M = 5000.0


def static_record(positions: list[list[float]], end_s: float = 7200.0):
    """Sensors that never move: times (2,) and positions (2, n, 2)."""
    points = np.array(positions, dtype=float)
    return np.array([0.0, end_s]), np.stack([points, points])


def eastward_tracks(offsets_y_m: list[float], *, x0_m: float = 40000.0,
                    speed_mps: float = 5.0, duration_s: float = 3600.0) -> TrackSet:
    """Tracks along +x from (x0, 50 km + offset), starting at t = 0."""
    count = len(offsets_y_m)
    starts = np.column_stack([np.full(count, x0_m), 50000.0 + np.asarray(offsets_y_m)])
    return TrackSet(starts_m=starts, velocities_mps=np.tile([speed_mps, 0.0], (count, 1)),
                    start_times_s=np.zeros(count), duration_s=duration_s)


def test_a_static_sensor_detects_exactly_the_tracks_that_pass_within_r():
    times, positions = static_record([[50000.0, 50000.0]])
    tracks = eastward_tracks([0.0, 4999.0, 5001.0, -4999.0, -20000.0])
    counts = detection_counts(tracks, times_s=times, positions_m=positions, radius_m=RADIUS_M)
    assert counts.tolist() == [1, 1, 0, 1, 0]


def test_a_track_that_stops_short_of_the_disk_is_not_detected():
    times, positions = static_record([[50000.0, 50000.0]])
    # 5 m/s for 1 h from x = 30 km ends at 48 km: 2 km from the sensor, inside r; 2 m/s: 37.2 km.
    assert detection_counts(eastward_tracks([0.0], x0_m=30000.0), times_s=times,
                            positions_m=positions, radius_m=RADIUS_M).tolist() == [1]
    short = eastward_tracks([0.0], x0_m=30000.0, speed_mps=2.0)   # ends 12.8 km away
    assert detection_counts(short, times_s=times, positions_m=positions,
                            radius_m=RADIUS_M).tolist() == [0]


def test_k_distinct_sensors_are_counted_once_each():
    times, positions = static_record([[40000.0, 50000.0], [45000.0, 51000.0],
                                      [60000.0, 58000.0]])
    counts = detection_counts(eastward_tracks([0.0]), times_s=times, positions_m=positions,
                              radius_m=RADIUS_M)
    assert counts.tolist() == [2]


def test_detection_uses_the_sensor_position_at_the_same_time():
    # The sensor sits on the track's line, but leaves before the target gets there.
    times = np.array([0.0, 1000.0, 7200.0])
    positions = np.array([[[45000.0, 50000.0]], [[45000.0, 90000.0]], [[45000.0, 90000.0]]])
    track = eastward_tracks([0.0], x0_m=30000.0)   # reaches x = 40 km at t = 2000 s
    assert detection_counts(track, times_s=times, positions_m=positions,
                            radius_m=RADIUS_M).tolist() == [0]
    stays = np.array([[[45000.0, 50000.0]]] * 3)
    assert detection_counts(track, times_s=times, positions_m=stays,
                            radius_m=RADIUS_M).tolist() == [1]


def test_an_inactive_sensor_detects_nothing():
    times, positions = static_record([[50000.0, 50000.0]])
    counts = detection_counts(eastward_tracks([0.0]), times_s=times, positions_m=positions,
                              radius_m=RADIUS_M, active=np.zeros((2, 1), dtype=bool))
    assert counts.tolist() == [0]


def test_tracks_outside_the_record_are_refused():
    times, positions = static_record([[50000.0, 50000.0]], end_s=1800.0)
    with pytest.raises(ValueError, match='tracks'):
        detection_counts(eastward_tracks([0.0]), times_s=times, positions_m=positions,
                         radius_m=RADIUS_M)


def test_monte_carlo_matches_the_stadium_area_for_one_static_sensor_and_k_1():
    # One heading, one speed band: P = (2 r L + pi r^2) / |W| for a sensor far from the edges
    # (every track's detection region lies inside W whatever its start).
    track = TrackModel.create(duration_s=3600.0, speed_min_mps=2.0, speed_max_mps=2.0,
                              speed_samples=1, heading_samples=1)
    rng = np.random.default_rng(3)
    tracks = sample_tracks(track, roi=ROI, start_times_s=[0.0, 1800.0], tracks_per_time=20000,
                           rng=rng)
    times, positions = static_record([[50000.0, 50000.0]], end_s=5400.0)
    counts = detection_counts(tracks, times_s=times, positions_m=positions, radius_m=RADIUS_M)
    start_times, probabilities, errors = detection_probability_by_time(
        counts, tracks.start_times_s, required=1)
    length = 2.0 * 3600.0
    expected = (2.0 * RADIUS_M * length + math.pi * RADIUS_M ** 2) / (1e5 * 1e5)
    assert start_times.tolist() == [0.0, 1800.0]
    assert np.all(np.abs(probabilities - expected) < 4.0 * errors)
    assert np.all(errors < 0.01 * expected + 2e-3)


def test_disjoint_fovs_have_no_overlap_and_coincident_ones_overlap_by_1_minus_1_over_n():
    assert overlap_fraction(np.array([[0.0, 0.0], [10001.0, 0.0], [0.0, 20000.0]]),
                            RADIUS_M) == 0.0
    assert overlap_fraction(np.array([[0.0, 0.0]] * 3), RADIUS_M) == pytest.approx(2.0 / 3.0)
    # Two disks at distance r: lens area 2 r^2 acos(1/2) - r/2 sqrt(3 r^2).
    lens = 2.0 * RADIUS_M ** 2 * math.acos(0.5) - 0.5 * RADIUS_M * math.sqrt(3.0) * RADIUS_M
    expected = lens / (2.0 * math.pi * RADIUS_M ** 2)
    assert overlap_fraction(np.array([[0.0, 0.0], [RADIUS_M, 0.0]]), RADIUS_M,
                            per_side=200) == pytest.approx(expected, rel=0.02)


def test_union_mass_of_a_uniform_density_is_the_covered_area_fraction():
    mixture = GaussianMixture(means=[[50000.0, 50000.0]], covariances=[np.eye(2) * 1e14],
                              weights=[1.0], roi=ROI)
    xs, ys, density = mixture.grid(200, 200)
    points = np.stack(np.meshgrid(xs, ys), axis=-1)
    cell = (ROI.length_x_m / 200) ** 2
    one = union_mass(density, points, cell, np.array([[50000.0, 50000.0]]), RADIUS_M)
    expected = math.pi * RADIUS_M ** 2 / 1e10
    assert one == pytest.approx(expected, rel=0.03)
    two_same = union_mass(density, points, cell, np.array([[50000.0, 50000.0]] * 2), RADIUS_M)
    assert two_same == pytest.approx(one)
    apart = union_mass(density, points, cell,
                       np.array([[30000.0, 30000.0], [70000.0, 70000.0]]), RADIUS_M)
    assert apart == pytest.approx(2.0 * expected, rel=0.03)


def test_separations_and_obstacle_distances():
    positions = np.array([[[0.0, 0.0], [3.0, 4.0], [100.0, 0.0]],
                          [[0.0, 0.0], [0.0, 1.0], [100.0, 0.0]]])
    assert min_pairwise_distance(positions).tolist() == [5.0, 1.0]
    square = np.array([[10.0, 10.0], [20.0, 10.0], [20.0, 20.0], [10.0, 20.0]])
    distances = polygon_distances(np.array([[15.0, 15.0], [25.0, 15.0], [23.0, 24.0]]), square)
    assert distances == pytest.approx([-5.0, 5.0, 5.0])
    nearest = min_obstacle_distance(positions, [square])
    assert nearest == pytest.approx([math.hypot(7.0, 6.0), math.hypot(10.0, 9.0)])


def gaussian_on_grid(sigma_m: float = 7000.0):
    mixture = GaussianMixture(means=[[50000.0, 50000.0]], covariances=[np.eye(2) * sigma_m ** 2],
                              weights=[1.0], roi=ROI)
    xs, ys, density = mixture.grid(100, 100)
    return mixture, np.stack(np.meshgrid(xs, ys), axis=-1), density


def test_self_distance_of_a_gaussian_is_sigma_root_pi():
    _, _, density = gaussian_on_grid()
    # Y - Y' ~ N(0, 2 sigma^2 I): its length is Rayleigh with mean sigma sqrt(pi)
    assert density_self_distance(density, (1000.0, 1000.0)) == pytest.approx(
        7000.0 * math.sqrt(math.pi), rel=1e-3)


def test_energy_distance_vanishes_for_a_large_sample_of_f_star_and_grows_with_the_offset():
    mixture, points, density = gaussian_on_grid()
    self_distance = density_self_distance(density, (1000.0, 1000.0))
    many = energy_distance(mixture.sample(3000, np.random.default_rng(1)), density, points,
                           self_distance_m=self_distance)
    near = energy_distance(np.array([[52000.0, 50000.0]]), density, points,
                           self_distance_m=self_distance)
    far = energy_distance(np.array([[20000.0, 50000.0]]), density, points,
                          self_distance_m=self_distance)
    assert abs(many) < 20.0                              # ~ self distance / 3000 = 4 m
    assert 0.0 < near < far
    # E|x - Y| = d + sigma^2 / (2 d) to first order in sigma / d, at d = 30 km
    assert far == pytest.approx(2 * (30000.0 + 7000.0 ** 2 / 60000.0) - self_distance,
                                rel=0.002)


def test_n_samples_of_f_star_are_at_the_self_distance_over_n_on_average():
    mixture, points, density = gaussian_on_grid()
    self_distance = density_self_distance(density, (1000.0, 1000.0))
    rng = np.random.default_rng(2)
    values = [energy_distance(mixture.sample(12, rng), density, points,
                              self_distance_m=self_distance) for _ in range(400)]
    assert np.mean(values) == pytest.approx(self_distance / 12, rel=0.1)


def test_following_compares_a_fleet_with_sampled_fleets_of_its_size():
    mixture, _, _ = gaussian_on_grid()
    rng = np.random.default_rng(5)
    on = following(mixture, np.array([[50000.0, 50000.0], [57000.0, 50000.0],
                                      [43000.0, 50000.0], [50000.0, 57000.0]]),
                   radius_m=RADIUS_M, cell_m=1000.0, draws=8, rng=rng)
    away = following(mixture, np.array([[10000.0, 10000.0]] * 4), radius_m=RADIUS_M,
                     cell_m=1000.0, draws=8, rng=rng)
    assert on.fov_mass > 0.5 > away.fov_mass == pytest.approx(0.0, abs=1e-9)
    assert on.energy_distance_m < on.sampled_energy_distance_m < away.energy_distance_m
    assert 0.0 < on.sampled_fov_mass < 1.0
    assert away.sampled_fov_mass == pytest.approx(on.sampled_fov_mass, rel=0.3)


def test_turn_statistics_of_a_known_record():
    times = np.arange(5.0)
    # AUV 0 turns 20 deg per step across the wrap; AUV 1 holds its heading, its command flips.
    headings = np.radians([[170.0, 0.0], [-170.0, 0.0], [-150.0, 0.0], [-130.0, 0.0],
                           [-110.0, 0.0]])
    commands = np.radians([[0.0, 0.0], [0.0, 180.0], [0.0, 0.0], [0.0, 120.0], [0.0, 120.0]])
    escaping = np.zeros((5, 2), dtype=bool)
    escaping[3, 1] = True
    stats = turn_statistics(times, headings, commands, escaping, np.ones((5, 2), dtype=bool),
                            fast_deg_s=10.0)
    np.testing.assert_allclose(stats.per_auv_turn_rate_deg_s, [20.0, 0.0], atol=1e-9)
    assert stats.mean_turn_rate_deg_s == pytest.approx(10.0)
    assert stats.fast_turn_fraction == pytest.approx(0.5)
    assert stats.max_command_change_deg == pytest.approx(180.0)
    assert stats.command_flip_fraction == pytest.approx(3 / 8)       # 180, 180 and 120 deg
    assert stats.escaping_flip_fraction == pytest.approx(1 / 3)      # the one into the escape
    # A step counts only while the AUV is active at both ends.
    active = np.ones((5, 2), dtype=bool)
    active[2:, 0] = False
    partial = turn_statistics(times, headings, commands, escaping, active)
    np.testing.assert_allclose(partial.per_auv_turn_rate_deg_s, [20.0, 0.0], atol=1e-9)
    assert partial.mean_turn_rate_deg_s == pytest.approx(20.0 / 5)
    with pytest.raises(ValueError, match='active: no step'):
        turn_statistics(times, headings, commands, escaping, np.zeros((5, 2), dtype=bool))
    with pytest.raises(ValueError, match='headings_rad and commands_rad'):
        turn_statistics(times, headings, commands[:, :1], escaping, active)


def test_static_detection_is_the_fine_record_of_sensors_that_never_move():
    track = TrackModel.create(duration_s=3600.0, speed_min_mps=1.0, speed_max_mps=5.0,
                              speed_samples=4, heading_samples=36)
    tracks = sample_tracks(track, roi=ROI, start_times_s=[0.0, 600.0, 1200.0],
                           tracks_per_time=400, rng=np.random.default_rng(3))
    sensors = np.array([[50000.0, 50000.0], [54000.0, 50000.0], [52000.0, 53000.0],
                        [20000.0, 70000.0]])
    starts, probabilities, errors = static_detection(tracks, sensors, radius_m=RADIUS_M,
                                                     required=2)
    times, positions = static_record(sensors.tolist(), end_s=4800.0)
    counts = detection_counts(tracks, times_s=times, positions_m=positions, radius_m=RADIUS_M,
                              resolution_s=10.0)
    expected = detection_probability_by_time(counts, tracks.start_times_s, required=2)
    np.testing.assert_array_equal(starts, expected[0])
    np.testing.assert_allclose(probabilities, expected[1])
    np.testing.assert_allclose(errors, expected[2])
    assert 0.0 < probabilities.mean() < 1.0


def test_mean_and_standard_error_of_draws():
    assert mean_and_standard_error([1.0, 2.0, 3.0, 6.0]) == pytest.approx(
        (3.0, math.sqrt(14.0 / 3.0) / 2.0))
    assert mean_and_standard_error([0.25]) == (0.25, 0.0)
    with pytest.raises(ValueError, match='no values'):
        mean_and_standard_error([])
