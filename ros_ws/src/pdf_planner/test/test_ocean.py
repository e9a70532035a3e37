"""Tests of the synthetic ground-truth ocean (the shelf flow) and of how a scenario names it."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pdf_planner.core.ocean.field import sample_grid
from pdf_planner.core.ocean.source import ocean_from_scenario
from pdf_planner.core.ocean.synthetic import SyntheticShelfOcean
from pdf_planner.core.scenario.settings import ShelfFlowParams
from pdf_planner.core.scenario import ScenarioError, default_scenario_path, load_scenario
from pdf_planner.core.scenario.settings import build_section

L1, L2 = 90000.0, 82510.0


def _grid_points(count: int = 40) -> np.ndarray:
    xs, ys = np.meshgrid(np.linspace(0.0, L1, count), np.linspace(0.0, L2, count))
    return np.column_stack([xs.ravel(), ys.ravel()])


@pytest.mark.parametrize('seed', [0, 7, 123])
def test_synthetic_speeds_are_shelf_like(seed):
    ocean = SyntheticShelfOcean(length_x_m=L1, length_y_m=L2, seed=seed)
    points = _grid_points()
    speeds = np.concatenate([np.hypot(*ocean.velocity(points, t).T)
                             for t in np.linspace(0.0, 32400.0, 19)])
    assert speeds.min() >= 0.1
    assert speeds.max() <= 0.5
    assert speeds.std() > 0.02          # not a uniform current


def test_synthetic_is_deterministic_from_the_seed():
    points = _grid_points(10)
    times = np.linspace(0.0, 32400.0, len(points))
    first = SyntheticShelfOcean(length_x_m=L1, length_y_m=L2, seed=5).velocity(points, times)
    again = SyntheticShelfOcean(length_x_m=L1, length_y_m=L2, seed=5).velocity(points, times)
    other = SyntheticShelfOcean(length_x_m=L1, length_y_m=L2, seed=6).velocity(points, times)
    np.testing.assert_array_equal(first, again)
    assert np.abs(first - other).max() > 0.01


def test_scalar_and_array_times_agree_and_tide_has_m2_period():
    ocean = SyntheticShelfOcean(length_x_m=L1, length_y_m=L2, seed=3,
                                params=ShelfFlowParams(eddy_count=0))
    points = _grid_points(5)
    at_array = ocean.velocity(points, np.full(len(points), 1000.0))
    np.testing.assert_allclose(ocean.velocity(points, 1000.0), at_array, atol=1e-15)
    period = ShelfFlowParams().tide_period_s
    np.testing.assert_allclose(ocean.velocity(points, 1000.0 + period), at_array, atol=1e-12)
    assert np.abs(ocean.velocity(points, 1000.0 + period / 2) - at_array).max() > 0.1


def numpy_velocity_at(ocean: SyntheticShelfOcean, points: np.ndarray, time_s: float) -> np.ndarray:
    """The shelf flow at one time in plain numpy, term by term (the compiled path's
    reference)."""
    p = ocean.params
    offshore = (points - ocean._centre) @ ocean._cross
    speed = p.mean_speed_mps * (1.0 + p.mean_shear_fraction * np.tanh(
        offshore * ocean._inv_half_width))
    result = speed[:, None] * ocean._along
    phase = ocean._omega * np.asarray(time_s) - ocean._tide_phase
    result += math.cos(phase) * ocean._tide_major + math.sin(phase) * ocean._tide_minor
    offset = points[:, None, :] - (ocean._eddy_start + time_s * ocean._eddy_drift)
    weight = ocean._eddy_gain * np.exp(
        0.5 - (offset * offset).sum(axis=2) * ocean._eddy_half_inv_r2)
    swirl = np.einsum('nk,nki->ni', weight, offset)
    result[:, 0] -= swirl[:, 1]
    result[:, 1] += swirl[:, 0]
    return result


@pytest.mark.parametrize('eddies', [0, 1, 3, 6])
def test_the_compiled_flow_at_one_time_equals_numpy_to_rounding(eddies):
    """The same operations in the same order: equal but for the last bit of an exponential
    (numpy's vectorized exp on AVX-512 hardware is not libm's, seen 1 ulp apart)."""
    ocean = SyntheticShelfOcean(length_x_m=L1, length_y_m=L2, seed=eddies,
                                params=ShelfFlowParams(eddy_count=eddies))
    rng = np.random.default_rng(eddies)
    for time_s in (0.0, 1234.5, 32400.0):
        for count in (1, 12, 400):
            points = rng.uniform([-5000.0, -5000.0], [L1 + 5000.0, L2 + 5000.0], (count, 2))
            np.testing.assert_allclose(ocean.velocity(points, time_s),
                                       numpy_velocity_at(ocean, points, time_s),
                                       rtol=0.0, atol=1e-15)


def test_synthetic_flow_is_divergence_free():
    ocean = SyntheticShelfOcean(length_x_m=L1, length_y_m=L2, seed=9)
    points = _grid_points(12)[1:-1]
    step = 1.0
    dudx = (ocean.velocity(points + [step, 0.0], 600.0)[:, 0]
            - ocean.velocity(points - [step, 0.0], 600.0)[:, 0]) / (2 * step)
    dvdy = (ocean.velocity(points + [0.0, step], 600.0)[:, 1]
            - ocean.velocity(points - [0.0, step], 600.0)[:, 1]) / (2 * step)
    vorticity_scale = 0.06 / 18000.0
    assert np.abs(dudx + dvdy).max() < 1e-3 * vorticity_scale


def test_bad_arguments_are_refused():
    ocean = SyntheticShelfOcean(length_x_m=L1, length_y_m=L2, seed=7)
    with pytest.raises(ValueError, match='points'):
        ocean.velocity(np.zeros((3, 3)), 0.0)
    with pytest.raises(ValueError, match='t:'):
        ocean.velocity(np.zeros((3, 2)), np.zeros(2))
    with pytest.raises(ScenarioError, match='current.synthetic.eddy_radius_m: must be > 0'):
        build_section(ShelfFlowParams, {'eddy_radius_m': -1.0}, 'current.synthetic')
    with pytest.raises(ScenarioError, match='current.synthetic.colour: unknown field'):
        build_section(ShelfFlowParams, {'colour': 1.0}, 'current.synthetic')


def test_scenario_builds_the_synthetic_ocean():
    scenario = load_scenario(default_scenario_path())
    ocean = ocean_from_scenario(scenario)
    assert isinstance(ocean, SyntheticShelfOcean)
    assert ocean.seed == scenario.seed
    inputs, targets = sample_grid(ocean, length_x_m=L1, length_y_m=L2, grid=(3, 4),
                                  times_s=np.array([0.0, 60.0]))
    assert inputs.shape == (24, 3) and targets.shape == (24, 2)
    np.testing.assert_allclose(targets[12:], ocean.velocity(inputs[12:, :2], 60.0))
