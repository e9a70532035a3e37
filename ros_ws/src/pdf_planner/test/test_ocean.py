"""Tests of the ground-truth ocean: the synthetic shelf flow and the HF-radar netCDF loader."""
from __future__ import annotations

from datetime import datetime, timezone

import netCDF4
import numpy as np
import pytest

from pdf_planner.core.geodesy import GeoFrame
from pdf_planner.core.ocean import (GriddedOcean, ShelfFlowParams, SyntheticShelfOcean,
                                    load_hfradar, ocean_from_scenario, sample_grid)
from pdf_planner.core.scenario import (Roi, ScenarioError, default_scenario_path, load_scenario,
                                       scenario_from_mapping)

L1, L2 = 90000.0, 82510.0
FRAME = GeoFrame.from_roi({'lon_west_deg': -74.1, 'lat_south_deg': 38.6}, Roi(L1, L2))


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
    with pytest.raises(ScenarioError, match='current.synthetic.eddy_radius_m'):
        ShelfFlowParams.from_section({'eddy_radius_m': -1.0})
    with pytest.raises(ScenarioError, match='current.synthetic.colour'):
        ShelfFlowParams.from_section({'colour': 1.0})


def test_scenario_builds_the_synthetic_ocean():
    scenario = load_scenario(default_scenario_path())
    ocean = ocean_from_scenario(scenario)
    assert isinstance(ocean, SyntheticShelfOcean)
    assert ocean.seed == scenario.seed
    inputs, targets = sample_grid(ocean, length_x_m=L1, length_y_m=L2, grid=(3, 4),
                                  times_s=np.array([0.0, 60.0]))
    assert inputs.shape == (24, 3) and targets.shape == (24, 2)
    np.testing.assert_allclose(targets[12:], ocean.velocity(inputs[12:, :2], 60.0))


# --- HF radar ------------------------------------------------------------------------------------

LONS = np.round(np.arange(-74.1, -72.7 + 1e-9, 0.05), 4)
LATS = np.round(np.arange(38.6, 39.5 + 1e-9, 0.05), 4)
FILL_CELL = (4, 6)       # (lat index, lon index) with _FillValue at time 0
NOISY_CELL = (10, 12)    # high GDOP with a bogus 5 m/s current at every time


def _expected_u(lon_index: np.ndarray) -> np.ndarray:
    return 0.1 + 0.01 * np.asarray(lon_index)


def _expected_v(time_index: float) -> float:
    return 0.2 + 0.05 * time_index


def _write_totals(path):
    """A tiny HFRNet-style totals file: u grows with the lon index, v with the time index."""
    with netCDF4.Dataset(path, 'w') as nc:
        nc.createDimension('time', None)
        nc.createDimension('lat', len(LATS))
        nc.createDimension('lon', len(LONS))
        times = nc.createVariable('time', 'i4', ('time',))
        times.units = 'seconds since 1970-01-01'
        times.calendar = 'gregorian'
        nc.createVariable('lat', 'f4', ('lat',))[:] = LATS
        nc.createVariable('lon', 'f4', ('lon',))[:] = LONS
        variables = {}
        for name, scale in (('u', 0.01), ('v', 0.01), ('DOPx', 0.01), ('DOPy', 0.01)):
            var = nc.createVariable(name, 'i2', ('time', 'lat', 'lon'), fill_value=-32567)
            var.scale_factor = scale
            var.add_offset = 0.0
            variables[name] = var
        start = datetime(2012, 6, 1, tzinfo=timezone.utc).timestamp()
        times[:] = start + 3600.0 * np.arange(3)
        for k in range(3):
            u = np.tile(_expected_u(np.arange(len(LONS))), (len(LATS), 1))
            v = np.full(u.shape, _expected_v(k))
            dop = np.full(u.shape, 0.6)
            u[NOISY_CELL] = v[NOISY_CELL] = 5.0
            dopx = dop.copy()
            dopx[NOISY_CELL] = 2.0
            if k == 0:
                u = np.ma.masked_array(u, mask=np.zeros(u.shape, bool))
                u[FILL_CELL] = np.ma.masked
            variables['u'][k] = u
            variables['v'][k] = v
            variables['DOPx'][k] = dopx
            variables['DOPy'][k] = dop


def _local(lon_index: int, lat_index: int) -> list[float]:
    return list(FRAME.to_local_m(np.array(LONS[lon_index]), np.array(LATS[lat_index])))


def test_hfradar_loader_interpolates_and_masks(tmp_path):
    path = tmp_path / 'totals.nc'
    _write_totals(path)
    ocean = load_hfradar(path, frame=FRAME, gdop_max=1.25)
    assert isinstance(ocean, GriddedOcean)
    assert ocean.time_span_s == (0.0, 7200.0)
    # Grid nodes of clean cells: exact values; between times: linear in time.
    node = np.array([_local(3, 2)])
    np.testing.assert_allclose(ocean.velocity(node, 3600.0), [[_expected_u(3), _expected_v(1)]],
                               atol=1e-6)
    np.testing.assert_allclose(ocean.velocity(node, 1800.0)[0, 1], _expected_v(0.5), atol=1e-6)
    # Half way between two lon nodes: linear in space.
    between = np.array([np.mean([_local(3, 2), _local(4, 2)], axis=0)])
    np.testing.assert_allclose(ocean.velocity(between, 0.0)[0, 0], _expected_u(3.5), atol=1e-6)
    # The fill-value cell takes a neighbour's value, not the scaled fill value.
    fill = np.array([_local(FILL_CELL[1], FILL_CELL[0])])
    u_fill = ocean.velocity(fill, 0.0)[0, 0]
    assert u_fill == pytest.approx(_expected_u(FILL_CELL[1]), abs=0.0101)
    # The high-GDOP cell is masked: no 5 m/s current anywhere.
    noisy = np.array([_local(NOISY_CELL[1], NOISY_CELL[0])])
    assert np.abs(ocean.velocity(noisy, 3600.0)).max() < 1.0
    unmasked = load_hfradar(path, frame=FRAME, gdop_max=None)
    np.testing.assert_allclose(unmasked.velocity(noisy, 3600.0), [[5.0, 5.0]], atol=1e-3)
    assert 'gdop_max 1.25' in ocean.describe()


def test_hfradar_start_time_and_errors(tmp_path):
    path = tmp_path / 'totals.nc'
    _write_totals(path)
    shifted = load_hfradar(path, frame=FRAME, gdop_max=1.25,
                           start_time=datetime(2012, 6, 1, 1, 0))
    assert shifted.time_span_s == (-3600.0, 3600.0)
    with pytest.raises(ValueError, match='no valid current'):
        load_hfradar(path, frame=FRAME, gdop_max=0.1)
    with pytest.raises(ValueError, match='cannot read'):
        load_hfradar(tmp_path / 'missing.nc', frame=FRAME)


def test_scenario_builds_the_hfradar_ocean(tmp_path):
    _write_totals(tmp_path / 'totals.nc')
    raw = {
        'name': 'hf', 'seed': 1,
        'roi': {'length_x_m': L1, 'length_y_m': L2, 'lon_west_deg': -74.1,
                'lat_south_deg': 38.6},
        'time': {'start_s': 0.0, 'end_s': 7200.0, 'step_s': 1.0},
        'current': {'source': 'hfradar', 'hfradar': {'path': 'totals.nc', 'gdop_max': 1.25}},
    }
    scenario = scenario_from_mapping(raw, source_path=tmp_path / 'mission.yaml')
    ocean = ocean_from_scenario(scenario)
    np.testing.assert_allclose(ocean.velocity(np.array([_local(3, 2)]), 0.0),
                               [[_expected_u(3), _expected_v(0)]], atol=1e-6)
    raw['current']['hfradar']['path'] = 'nowhere.nc'
    with pytest.raises(ScenarioError, match='current.hfradar.path'):
        ocean_from_scenario(scenario_from_mapping(raw, source_path=tmp_path / 'mission.yaml'))
    raw['current']['source'] = 'wind'
    with pytest.raises(ScenarioError, match='current.source'):
        ocean_from_scenario(scenario_from_mapping(raw))
