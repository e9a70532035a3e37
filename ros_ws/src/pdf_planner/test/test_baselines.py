"""Baselines: station keeping and density-weighted Lloyd coverage."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import truncnorm

from pdf_planner.core.evaluation.baselines import (BaselineSettings, LloydCoverage, approach,
                                                   lloyd_steering, nearest_site)
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.scenario import Roi, ScenarioError, load_scenario, scenario_from_mapping

ROI = Roi(length_x_m=60000.0, length_y_m=40000.0)


def gaussian(mean: list[float], variance_m2: float = 4e7) -> GaussianMixture:
    return GaussianMixture(means=[mean], covariances=[np.eye(2) * variance_m2], weights=[1.0],
                           roi=ROI)


def fly(lloyd: LloydCoverage, positions: np.ndarray, mixture: GaussianMixture, *,
        steps: int, dt_s: float = 60.0) -> np.ndarray:
    """Kinematic AUVs under the Lloyd law (approach toward each centroid)."""
    positions = positions.copy()
    for _ in range(steps):
        centroids = [lloyd.centroid(j, positions, mixture) for j in range(len(positions))]
        for j, goal in enumerate(centroids):
            heading, speed = approach(positions[j], goal, speed_max_mps=2.0,
                                      time_constant_s=300.0)
            positions[j] += dt_s * speed * np.array([math.cos(heading), math.sin(heading)])
    return positions


def test_a_single_auv_converges_to_the_density_centroid():
    mixture = gaussian([20000.0, 25000.0])
    lloyd = LloydCoverage(ROI, cell_m=500.0)
    centroid = lloyd.centroid(0, np.array([[50000.0, 5000.0]]), mixture)
    sigma = math.sqrt(4e7)
    expected = [truncnorm.mean(-mean / sigma, (length - mean) / sigma, loc=mean, scale=sigma)
                for mean, length in ((20000.0, ROI.length_x_m), (25000.0, ROI.length_y_m))]
    assert centroid == pytest.approx(expected, abs=30.0)     # the W-truncated Gaussian's mean
    final = fly(lloyd, np.array([[50000.0, 5000.0]]), mixture, steps=400)
    assert final[0] == pytest.approx(centroid, abs=50.0)


def test_two_auvs_on_a_symmetric_density_settle_symmetrically_about_its_mode():
    mixture = gaussian([30000.0, 20000.0], variance_m2=1e8)
    lloyd = LloydCoverage(ROI, cell_m=1000.0)
    start = np.array([[10000.0, 5000.0], [50000.0, 35000.0]])
    final = fly(lloyd, start, mixture, steps=150, dt_s=120.0)
    assert final.mean(axis=0) == pytest.approx([30000.0, 20000.0], abs=200.0)
    for j in range(2):
        assert final[j] == pytest.approx(lloyd.centroid(j, final, mixture), abs=100.0)
    assert np.hypot(*(final[0] - final[1])) > 5000.0


def test_cells_exclude_the_known_obstacles():
    mixture = gaussian([20000.0, 20000.0], variance_m2=1e7)
    lloyd = LloydCoverage(ROI, cell_m=500.0)
    lloyd.set_obstacles([np.array([[15000.0, 15000.0], [25000.0, 15000.0], [25000.0, 20000.0],
                                   [15000.0, 20000.0]])])
    centroid = lloyd.centroid(0, np.array([[20000.0, 20000.0]]), mixture)
    assert centroid[1] > 21000.0          # the southern half of the mass is inside the obstacle


def test_station_keeping_is_proportional_and_capped():
    assert approach(np.zeros(2), np.zeros(2), speed_max_mps=2.0, time_constant_s=300.0) == \
        (0.0, 0.0)
    heading, speed = approach(np.zeros(2), np.array([0.0, 150.0]), speed_max_mps=2.0,
                              time_constant_s=300.0)
    assert heading == pytest.approx(math.pi / 2) and speed == pytest.approx(0.5)
    assert approach(np.zeros(2), np.array([-9000.0, 0.0]), speed_max_mps=2.0,
                    time_constant_s=300.0)[1] == 2.0


def test_lloyd_steering_turns_away_from_a_close_obstacle():
    pull = lloyd_steering(np.zeros(2), np.array([10000.0, 0.0]), np.zeros(2))
    assert pull == pytest.approx([1e-3, 0.0])
    steered = lloyd_steering(np.zeros(2), np.array([10000.0, 0.0]), np.array([5e-3, 0.0]))
    assert steered[0] < 0.0


def test_mode_is_read_from_the_planner_section_and_validated():
    from pdf_planner.core.scenario import default_scenario_path
    scenario = load_scenario(default_scenario_path())
    assert BaselineSettings.from_scenario(scenario).mode == 'pdf'
    raw = dict(scenario.raw)
    raw['planner'] = {**raw['planner'], 'mode': 'voronoi'}
    with pytest.raises(ScenarioError, match='planner.mode'):
        BaselineSettings.from_scenario(scenario_from_mapping(raw))
    raw['planner'] = {**raw['planner'], 'mode': 'lloyd', 'baseline_time_constant_s': 0.0}
    with pytest.raises(ScenarioError, match='baseline_time_constant_s'):
        BaselineSettings.from_scenario(scenario_from_mapping(raw))


def test_the_baselines_answer_through_one_interface():
    from pdf_planner.core.evaluation.baselines import StationKeeping, baseline_of
    from pdf_planner.core.planning.potential import PlannerParams, PotentialField
    field = PotentialField(PlannerParams(
        attraction_weight=1.0, energy_weight=1.0, repulsion_gain=200.0, auv_influence_m=1e4,
        obstacle_influence_m=5e3, auv_radius_m=50.0, fov_radius_m=5e3, speed_mps=2.0), ROI)
    settings = BaselineSettings(mode='static', time_constant_s=100.0)
    station = baseline_of(settings, ROI, speed_max_mps=2.0)
    assert isinstance(station, StationKeeping)
    fleet = np.array([[10000.0, 10000.0], [30000.0, 20000.0]])
    assert station.command(0, fleet, gaussian([50000.0, 20000.0]), field, 0.0).speed_mps == 0.0
    moved = station.command(0, fleet + [100.0, 0.0], gaussian([50000.0, 20000.0]), field, 0.0)
    assert moved.heading_rad == pytest.approx(math.pi) and moved.speed_mps == pytest.approx(1.0)
    lloyd = baseline_of(BaselineSettings(mode='lloyd'), ROI, speed_max_mps=2.0)
    mixture = gaussian([50000.0, 20000.0])
    alone = lloyd.command(0, np.array([[10000.0, 10000.0], [np.nan, np.nan]]), mixture, field,
                          0.0)                          # AUV 1 unsteered: W is AUV 0's cell
    assert alone.heading_rad == pytest.approx(math.atan2(10000.0, 40000.0), abs=0.02)
    assert alone.speed_mps == 2.0
    assert lloyd.coverage.centroid(0, fleet, mixture)[0] < 25000.0   # shared: its west part
    assert baseline_of(BaselineSettings(mode='pdf'), ROI, speed_max_mps=2.0) is None


def test_the_voronoi_labels_are_those_of_argmin_ties_and_nan_included():
    rng = np.random.default_rng(4)
    points = rng.uniform(0.0, 1000.0, (500, 2))
    for sites in (rng.uniform(0.0, 1000.0, (7, 2)),
                  np.repeat(rng.uniform(0.0, 1000.0, (3, 2)), 2, axis=0),   # equal sites
                  np.array([[0.0, 0.0], [np.nan, 1.0], [500.0, 500.0], [np.nan, 2.0]])):
        squared = ((points[:, None, :] - sites[None, :, :]) ** 2).sum(axis=-1)
        np.testing.assert_array_equal(nearest_site(points, sites), np.argmin(squared, axis=1))
