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
ROI = Roi(L1, L2)
FRAME = GeoFrame.from_roi({'lon_west_deg': -74.1, 'lat_south_deg': 38.6}, ROI)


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


HFRNET_NAMES = {'lat': 'lat', 'lon': 'lon', 'u': 'u', 'v': 'v'}
ERDDAP_NAMES = {'lat': 'latitude', 'lon': 'longitude', 'u': 'water_u', 'v': 'water_v'}


def _write_totals(path, *, lons=LONS, lats=LATS, names=HFRNET_NAMES, units='m s-1',
                  valid_fraction=1.0, descending_lat=False):
    """A tiny HFRNet-style totals file: u grows with the lon index, v with the time index; u and
    v in units (scaled to match: cm/s values are 100 times larger; None: no attribute); only
    valid_fraction of the cells valid (the others _FillValue), by a seeded draw; the latitude
    axis north to south if descending_lat (the same current)."""
    rows = slice(None, None, -1) if descending_lat else slice(None)
    speed_scale = 100.0 if units and units.startswith('c') else 1.0
    with netCDF4.Dataset(path, 'w') as nc:
        nc.createDimension('time', None)
        nc.createDimension('lat', len(lats))
        nc.createDimension('lon', len(lons))
        times = nc.createVariable('time', 'i4', ('time',))
        times.units = 'seconds since 1970-01-01'
        times.calendar = 'gregorian'
        nc.createVariable(names['lat'], 'f4', ('lat',))[:] = lats[rows]
        nc.createVariable(names['lon'], 'f4', ('lon',))[:] = lons
        variables = {}
        for role, scale in (('u', 0.01 * speed_scale), ('v', 0.01 * speed_scale),
                            ('DOPx', 0.01), ('DOPy', 0.01)):
            var = nc.createVariable(names.get(role, role), 'i2', ('time', 'lat', 'lon'),
                                    fill_value=-32567)
            var.scale_factor = scale
            var.add_offset = 0.0
            if role in ('u', 'v') and units is not None:
                var.units = units
            variables[role] = var
        dropped = np.random.default_rng(3).random((len(lats), len(lons))) > valid_fraction
        start = datetime(2012, 6, 1, tzinfo=timezone.utc).timestamp()
        times[:] = start + 3600.0 * np.arange(3)
        for k in range(3):
            u = np.tile(_expected_u(np.arange(len(lons))), (len(lats), 1))
            v = np.full(u.shape, _expected_v(k))
            dop = np.full(u.shape, 0.6)
            u[NOISY_CELL] = v[NOISY_CELL] = 5.0
            dopx = dop.copy()
            dopx[NOISY_CELL] = 2.0
            u = np.ma.masked_array(u * speed_scale, mask=dropped.copy())
            if k == 0:
                u[FILL_CELL] = np.ma.masked
            variables['u'][k] = u[rows]
            variables['v'][k] = (v * speed_scale)[rows]
            variables['DOPx'][k] = dopx[rows]
            variables['DOPy'][k] = dop[rows]


def _local(lon_index: int, lat_index: int) -> list[float]:
    return list(FRAME.to_local_m(np.array(LONS[lon_index]), np.array(LATS[lat_index])))


def test_hfradar_loader_interpolates_and_masks(tmp_path):
    path = tmp_path / 'totals.nc'
    _write_totals(path)
    ocean = load_hfradar(path, frame=FRAME, roi=ROI, gdop_max=1.25)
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
    unmasked = load_hfradar(path, frame=FRAME, roi=ROI, gdop_max=None)
    np.testing.assert_allclose(unmasked.velocity(noisy, 3600.0), [[5.0, 5.0]], atol=1e-3)
    assert 'gdop_max 1.25' in ocean.describe()


def test_hfradar_start_time_and_errors(tmp_path):
    path = tmp_path / 'totals.nc'
    _write_totals(path)
    shifted = load_hfradar(path, frame=FRAME, roi=ROI, gdop_max=1.25,
                           start_time=datetime(2012, 6, 1, 1, 0))
    assert shifted.time_span_s == (-3600.0, 3600.0)
    with pytest.raises(ValueError, match='no time has 50 % of W within 10000 m of a valid cell'):
        load_hfradar(path, frame=FRAME, roi=ROI, gdop_max=0.1)
    with pytest.raises(ValueError, match='cannot read'):
        load_hfradar(tmp_path / 'missing.nc', frame=FRAME, roi=ROI)


def _sample_velocity(ocean) -> np.ndarray:
    points = np.array([_local(3, 2), _local(10, 7), [45000.0, 41000.0]])
    return np.concatenate([ocean.velocity(points, 0.0), ocean.velocity(points, 5400.0)])


@pytest.mark.parametrize('variant', [
    {'lons': LONS + 360.0},                     # longitudes 0..360
    {'names': ERDDAP_NAMES},                    # ERDDAP's variable names
    {'units': 'cm s-1'},                        # centimetres per second
    {'units': 'm/s'},
    {'descending_lat': True},                   # latitudes north to south
])
def test_hfradar_files_of_other_conventions_give_the_same_current(tmp_path, variant):
    _write_totals(tmp_path / 'reference.nc')
    _write_totals(tmp_path / 'variant.nc', **variant)
    reference = load_hfradar(tmp_path / 'reference.nc', frame=FRAME, roi=ROI, gdop_max=1.25)
    other = load_hfradar(tmp_path / 'variant.nc', frame=FRAME, roi=ROI, gdop_max=1.25)
    # to 1e-5 m/s: a float32 longitude near 286 degrees is a few metres off its -74 twin
    np.testing.assert_allclose(_sample_velocity(other), _sample_velocity(reference), atol=1e-5)


@pytest.mark.parametrize('variant, message', [
    ({'units': None}, 'u has no units attribute'),
    ({'units': 'knots'}, "u is in 'knots'; expected one of"),
    ({'lons': LONS + 10.0}, r'the grid spans lon -64.100..-62.700, lat 38.600..39.500, which '
                            r'does not cover W \(lon -74.1..-73.059, lat 38.6..39.342\)'),
    ({'lats': LATS + 0.5}, 'does not cover W'),
    ({'valid_fraction': 0.03}, r'no time has 50 % of W within 10000 m of a valid cell .*at '
                               r'best \d+ % of W is, and \d+ % of the cells over W are valid'),
    ({'names': {**HFRNET_NAMES, 'u': 'east'}},
     r'no variable for u \(tried u, water_u and standard_name eastward_sea_water_velocity\)'),
])
def test_hfradar_files_that_would_mislead_are_refused_with_the_reason(tmp_path, variant,
                                                                      message):
    _write_totals(tmp_path / 'bad.nc', **variant)
    with pytest.raises(ValueError, match=message):
        load_hfradar(tmp_path / 'bad.nc', frame=FRAME, roi=ROI, gdop_max=1.25)


def test_hfradar_cells_far_from_data_are_zero_and_a_time_known_too_little_is_dropped(tmp_path):
    _write_totals(tmp_path / 'totals.nc')      # a cell over W masked at time 0 only
    capped = load_hfradar(tmp_path / 'totals.nc', frame=FRAME, roi=ROI, gdop_max=None,
                          max_fill_m=3000.0)   # less than a cell: it is unknown at time 0
    fill = np.array([_local(FILL_CELL[1], FILL_CELL[0])])
    np.testing.assert_allclose(capped.velocity(fill, 0.0), [[0.0, 0.0]], atol=1e-4)  # 0.16 filled
    np.testing.assert_allclose(capped.velocity(fill, 3600.0),
                               [[_expected_u(FILL_CELL[1]), _expected_v(1)]], atol=1e-6)
    assert '3 of 3 times' in capped.describe()
    assert 'farther than 3000 m from data (current zero there)' in capped.describe()
    strict = load_hfradar(tmp_path / 'totals.nc', frame=FRAME, roi=ROI, gdop_max=None,
                          max_fill_m=3000.0, min_known_fraction=1.0)
    assert strict.time_span_s == (3600.0, 7200.0) and '2 of 3 times' in strict.describe()


def test_hfradar_times_must_cover_the_mission(tmp_path):
    _write_totals(tmp_path / 'totals.nc')      # hourly, 0 to 2 h
    covered = load_hfradar(tmp_path / 'totals.nc', frame=FRAME, roi=ROI,
                           mission_s=(0.0, 7200.0))
    assert covered.time_span_s == (0.0, 7200.0)
    with pytest.raises(ValueError, match=r'leave 7200 s of the mission 0\.\.14400 s without '
                                         r'data, from 7200 s \(current.hfradar.max_time_gap_s'):
        load_hfradar(tmp_path / 'totals.nc', frame=FRAME, roi=ROI, mission_s=(0.0, 14400.0))
    assert load_hfradar(tmp_path / 'totals.nc', frame=FRAME, roi=ROI, mission_s=(0.0, 14400.0),
                        max_time_gap_s=7200.0).time_span_s == (0.0, 7200.0)
    strict = dict(max_fill_m=3000.0, min_known_fraction=1.0)    # time 0 dropped: 1 h without
    with pytest.raises(ValueError, match=r'leave 3600 s .* from 0 s'):
        load_hfradar(tmp_path / 'totals.nc', frame=FRAME, roi=ROI, mission_s=(0.0, 7200.0),
                     max_time_gap_s=1800.0, **strict)


def test_an_opendap_url_reaches_netcdf_unchanged(tmp_path):
    raw = {
        'name': 'hf', 'seed': 1,
        'roi': {'length_x_m': L1, 'length_y_m': L2, 'lon_west_deg': -74.1,
                'lat_south_deg': 38.6},
        'time': {'start_s': 0.0, 'end_s': 7200.0, 'step_s': 1.0},
        'current': {'source': 'hfradar',
                    'hfradar': {'path': 'https://example.invalid/thredds/dodsC/totals.nc'}},
    }
    with pytest.raises(ScenarioError, match=r'current.hfradar.path: '
                       r'https://example.invalid/thredds/dodsC/totals.nc: cannot read'):
        ocean_from_scenario(scenario_from_mapping(raw, source_path=tmp_path / 'mission.yaml'))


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
    raw['time']['start_utc'] = '2012-06-01T01:00:00Z'      # t_0 one hour into the file
    shifted = ocean_from_scenario(scenario_from_mapping(raw, source_path=tmp_path / 'm.yaml'))
    assert shifted.time_span_s == (-3600.0, 3600.0)
    del raw['time']['start_utc']
    raw['current']['hfradar']['min_known_fraction'] = 1.5
    with pytest.raises(ScenarioError, match=r'current\.hfradar\.min_known_fraction: must be <= 1'):
        ocean_from_scenario(scenario_from_mapping(raw, source_path=tmp_path / 'mission.yaml'))
    del raw['current']['hfradar']['min_known_fraction']
    raw['time']['end_s'] = 14400.0                          # 2 h of data for a 4 h mission
    with pytest.raises(ScenarioError, match=r'current\.hfradar\.path: .*leave 7200 s of the '):
        ocean_from_scenario(scenario_from_mapping(raw, source_path=tmp_path / 'mission.yaml'))
    raw['time']['end_s'] = 7200.0
    raw['current']['hfradar']['path'] = 'nowhere.nc'
    with pytest.raises(ScenarioError, match='current.hfradar.path'):
        ocean_from_scenario(scenario_from_mapping(raw, source_path=tmp_path / 'mission.yaml'))
    raw['current']['source'] = 'wind'
    with pytest.raises(ScenarioError, match='current.source'):
        ocean_from_scenario(scenario_from_mapping(raw))
