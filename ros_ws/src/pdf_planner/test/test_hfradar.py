"""Tests of the HF-radar totals reader (core.hfradar): files as HFRNet, ERDDAP and Rutgers COOL
publish them, sets of hourly files, and the refusals of files that would mislead."""
from __future__ import annotations

import io
import re
import sys
from datetime import datetime, timedelta, timezone

import netCDF4
import numpy as np
import pytest
import yaml

from pdf_planner.runner import cli as runner_cli, mission as runner_mission
from pdf_planner.core.geometry.geodesy import GeoFrame
from pdf_planner.core.ocean.hfradar import load_hfradar
from pdf_planner.core.ocean.field import GriddedOcean
from pdf_planner.core.ocean.source import ocean_from_scenario
from pdf_planner.core.scenario import (Roi, ScenarioError, default_scenario_path,
                                       scenario_from_mapping)
from pdf_planner.core.scenario.settings import RoiSettings

L1, L2 = 90000.0, 82510.0
ROI = Roi(L1, L2)
FRAME = GeoFrame.from_roi(RoiSettings(length_x_m=L1, length_y_m=L2))     # the paper's corner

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
     r'holds no HF-radar totals: no variable for u \(tried u, water_u and standard_name '
     r'surface_eastward_sea_water_velocity or eastward_sea_water_velocity\)'),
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
    with pytest.raises(ValueError, match=r'no time covers t_0 = 0 s: the data kept begin at 3600 '
                                         r's of mission time'):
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


# --- Rutgers COOL / MARACOOS totals as published -------------------------------------------------

RU_START = datetime(2018, 3, 1, tzinfo=timezone.utc)
ERR_CELL = (7, 9)          # (lat index, lon index) with u_err 0.8 and a bogus current
RANGE_CELL = (12, 4)       # a current of 400 cm/s, beyond valid_max


def _ru_u(lon_index, hour):
    """u [m/s] of the Rutgers-layout files: grows with the lon index and the hour."""
    return 0.1 + 0.01 * np.asarray(lon_index) + 0.02 * hour


def _ru_v(hour):
    return -0.15 + 0.03 * hour


def _write_rucool(path, hours, *, time_units='days since 2006-01-01', packed=False,
                  levels=1, lats=LATS, with_err=True, offset_v=0.0):
    """Totals in RU COOL's layout (RU_MARA_*.nc): u, v over (time, z, lat, lon) with a
    one-level depth axis, float32 in cm/s with _FillValue -999 and valid_min/max +-300 (packed:
    'm/s' with scale_factor 0.01, as the 2022 files), CF-1.6 standard names, u_err and v_err,
    time in time_units; hours are the hours after RU_START."""
    with netCDF4.Dataset(path, 'w') as nc:
        nc.createDimension('time', None)
        nc.createDimension('z', levels)
        nc.createDimension('lat', len(lats))
        nc.createDimension('lon', len(LONS))
        time = nc.createVariable('time', 'f8', ('time',))
        time.units = time_units
        time.calendar = 'gregorian'
        time.standard_name = 'time'
        time[:] = netCDF4.date2num([RU_START.replace(tzinfo=None) + timedelta(hours=hour)
                                    for hour in hours], time_units, 'gregorian')
        nc.createVariable('z', 'f4', ('z',))[:] = np.zeros(levels)
        lat = nc.createVariable('lat', 'f4', ('lat',))
        lat.standard_name = 'latitude'
        lat[:] = lats
        lon = nc.createVariable('lon', 'f4', ('lon',))
        lon.standard_name = 'longitude'
        lon[:] = LONS
        dims = ('time', 'z', 'lat', 'lon')
        for role, standard in (('u', 'surface_eastward_sea_water_velocity'),
                               ('v', 'surface_northward_sea_water_velocity')):
            var = nc.createVariable(role, 'f4', dims, fill_value=-999.0)
            var.standard_name = standard
            var.units = 'm/s' if packed else 'cm/s'
            if packed:
                var.scale_factor = np.float32(0.01)
            var.valid_min = np.float32(-300.0)
            var.valid_max = np.float32(300.0)
        if with_err:
            for role in ('u_err', 'v_err'):
                var = nc.createVariable(role, 'f4', dims, fill_value=-999.0)
                var.units = '1'
        nc.set_auto_maskandscale(False)         # write the stored (packed) values as they are
        for k, hour in enumerate(hours):
            u = np.tile(_ru_u(np.arange(len(LONS)), hour), (len(lats), 1)) * 100.0
            v = np.full(u.shape, _ru_v(hour) + offset_v) * 100.0
            u[ERR_CELL] = v[ERR_CELL] = 250.0
            u[RANGE_CELL] = 400.0
            u[0, 0] = -999.0                    # _FillValue
            for level in range(levels):
                nc['u'][k, level] = u.astype('f4')
                nc['v'][k, level] = v.astype('f4')
                if with_err:
                    error = np.full(u.shape, 0.2, dtype='f4')
                    error[ERR_CELL] = 0.8
                    nc['u_err'][k, level] = error
                    nc['v_err'][k, level] = np.full(u.shape, 0.2, dtype='f4')


def _ru_node(lon_index, lat_index):
    return np.array([_local(lon_index, lat_index)])


def test_rucool_totals_as_published_are_read_without_edits(tmp_path):
    _write_rucool(tmp_path / 'RU_MARA_20180301T000000Z.nc', [0, 1, 2])
    ocean = load_hfradar(tmp_path / 'RU_MARA_20180301T000000Z.nc', frame=FRAME, roi=ROI)
    assert ocean.time_span_s == (0.0, 7200.0)        # t_0: the file's first time
    np.testing.assert_allclose(ocean.velocity(_ru_node(3, 2), 3600.0),
                               [[_ru_u(3, 1), _ru_v(1)]], atol=1e-6)
    # u_err 0.8 > 0.6 (Rutgers' threshold): masked and filled, not the bogus 2.5 m/s
    assert np.abs(ocean.velocity(_ru_node(ERR_CELL[1], ERR_CELL[0]), 0.0)).max() < 0.5
    assert not ocean.valid[0][ERR_CELL]
    # 400 cm/s lies beyond valid_max: masked
    assert abs(ocean.velocity(_ru_node(RANGE_CELL[1], RANGE_CELL[0]), 0.0)[0, 0]) < 0.5
    lenient = load_hfradar(tmp_path / 'RU_MARA_20180301T000000Z.nc', frame=FRAME, roi=ROI,
                           max_uncertainty=None)
    np.testing.assert_allclose(lenient.velocity(_ru_node(ERR_CELL[1], ERR_CELL[0]), 0.0),
                               [[2.5, 2.5]], atol=1e-3)     # a node, to float32 positions
    source = ocean.data_source()
    assert source['source'] == 'hfradar' and source['times_kept'] == 3
    assert source['valid_share_over_w'] < 1.0 and source['unknown_share_over_w'] == 0.0
    assert source['valid_share_over_w'] + source['filled_share_over_w'] == pytest.approx(1.0)
    assert source['first_utc'] == '2018-03-01T00:00:00Z'


@pytest.mark.parametrize('variant', [
    {'packed': True},                                          # m/s with scale_factor 0.01
    {'time_units': 'hours since 2018-03-01 00:00:00'},
    {'time_units': 'seconds since 1970-01-01'},
    {'time_units': 'minutes since 2018-02-28T23:00:00'},
])
def test_rucool_variants_give_the_same_current(tmp_path, variant):
    _write_rucool(tmp_path / 'reference.nc', [0, 1, 2])
    _write_rucool(tmp_path / 'variant.nc', [0, 1, 2], **variant)
    reference = load_hfradar(tmp_path / 'reference.nc', frame=FRAME, roi=ROI)
    other = load_hfradar(tmp_path / 'variant.nc', frame=FRAME, roi=ROI)
    points = np.array([_local(3, 2), _local(10, 7), [45000.0, 41000.0]])
    for time_s in (0.0, 5400.0):
        np.testing.assert_allclose(other.velocity(points, time_s),
                                   reference.velocity(points, time_s), atol=1e-6)
    assert other.time_span_s == (0.0, 7200.0)


def _fields(ocean):
    return ocean.t_s, ocean.velocity(np.array([_local(i, j) for i in range(0, 29, 3)
                                               for j in range(0, 19, 3)]), 1234.0), ocean.valid


def test_hourly_files_and_one_aggregated_file_give_the_same_field_to_the_bit(tmp_path):
    _write_rucool(tmp_path / 'aggregated.nc', [0, 1, 2, 3], time_units='hours since 2018-03-01')
    hourly = tmp_path / 'hourly'
    hourly.mkdir()
    for hour in range(4):       # names not in time order: the times decide
        _write_rucool(hourly / f'RU_MARA_{9 - hour}.nc', [hour])
    aggregated = load_hfradar(tmp_path / 'aggregated.nc', frame=FRAME, roi=ROI)
    files = sorted(str(path) for path in hourly.iterdir())
    for spec in (hourly, str(hourly / 'RU_MARA_*.nc'), files, files[::-1]):
        merged = load_hfradar(spec, frame=FRAME, roi=ROI)
        for left, right in zip(_fields(merged), _fields(aggregated)):
            assert np.array_equal(left, right)
        assert np.array_equal(merged._uv, aggregated._uv)
    assert '(4 files)' in load_hfradar(hourly, frame=FRAME, roi=ROI).describe()


def test_sets_of_files_follow_one_rule_each_for_duplicates_overlaps_and_grids(tmp_path):
    _write_rucool(tmp_path / 'a.nc', [0, 1, 2])
    _write_rucool(tmp_path / 'b.nc', [2, 3])          # overlaps a at 2 h with the same data
    merged = load_hfradar([str(tmp_path / 'b.nc'), str(tmp_path / 'a.nc')], frame=FRAME, roi=ROI)
    assert merged.t_s.tolist() == [0.0, 3600.0, 7200.0, 10800.0]
    _write_rucool(tmp_path / 'c.nc', [2], offset_v=0.1)     # 2 h again, other data
    with pytest.raises(ValueError, match=r'c.nc and a.nc both hold 2018-03-01T02:00:00Z with '
                                         r'different data'):
        load_hfradar([str(tmp_path / 'a.nc'), str(tmp_path / 'c.nc')], frame=FRAME, roi=ROI)
    _write_rucool(tmp_path / 'd.nc', [3], lats=LATS + 0.01)
    with pytest.raises(ValueError, match=r'd.nc and a.nc are on different grids'):
        load_hfradar([str(tmp_path / 'a.nc'), str(tmp_path / 'd.nc')], frame=FRAME, roi=ROI)


def _truncated(path):
    _write_rucool(path, [0, 1])
    data = path.read_bytes()
    path.write_bytes(data[:len(data) // 2])


def _no_totals(path):
    with netCDF4.Dataset(path, 'w') as nc:
        nc.createDimension('x', 3)
        nc.createVariable('temperature', 'f4', ('x',))[:] = [1.0, 2.0, 3.0]


@pytest.mark.parametrize('make, message', [
    (_truncated, r'RU_MARA_bad.nc: cannot read'),
    (_no_totals, r'RU_MARA_bad.nc: holds no HF-radar totals: no variable for lat'),
    (lambda path: path.write_text('not netCDF'), r'RU_MARA_bad.nc: cannot read as netCDF'),
    (lambda path: _write_rucool(path, [0], levels=3),
     r'RU_MARA_bad.nc: u has an axis z of 3 values; only singleton axes'),
])
def test_files_that_hold_no_usable_totals_are_refused_naming_the_file(tmp_path, make, message):
    make(tmp_path / 'RU_MARA_bad.nc')
    with pytest.raises(ValueError, match=message):
        load_hfradar(tmp_path / 'RU_MARA_bad.nc', frame=FRAME, roi=ROI)


def test_paths_that_name_no_files_are_refused(tmp_path):
    (tmp_path / 'empty').mkdir()
    with pytest.raises(ValueError, match=r'empty: the directory holds no netCDF file'):
        load_hfradar(tmp_path / 'empty', frame=FRAME, roi=ROI)
    with pytest.raises(ValueError, match=r'nothing\*.nc: the pattern matches no file'):
        load_hfradar(str(tmp_path / 'nothing*.nc'), frame=FRAME, roi=ROI)
    with pytest.raises(ValueError, match=r'expected a file, directory, glob or URL'):
        load_hfradar([], frame=FRAME, roi=ROI)


def test_a_mission_the_data_do_not_cover_is_refused(tmp_path):
    _write_rucool(tmp_path / 'totals.nc', [0, 1, 2, 5, 6])     # 3 h missing from 2 h
    with pytest.raises(ValueError, match=r'leave 10800 s of the mission 0\.\.21600 s without '
                                         r'data, from 7200 s'):
        load_hfradar(tmp_path / 'totals.nc', frame=FRAME, roi=ROI, mission_s=(0.0, 21600.0))
    with pytest.raises(ValueError, match=r'no time covers t_0 = 0 s: the data kept begin at '
                                         r'36000 s'):
        load_hfradar(tmp_path / 'totals.nc', frame=FRAME, roi=ROI, mission_s=(0.0, 7200.0),
                     start_time=datetime(2018, 2, 28, 14))


def _runner_refusal(tmp_path, path_spec, *extra):
    """The mission runner on the paper's scenario with the HF-radar current at path_spec: its
    exit code, stderr, and whether it went past validation (a node started, an output)."""
    out = tmp_path / 'run'
    with pytest.MonkeyPatch.context() as patch:
        started = []
        patch.setattr(runner_mission, 'start_node', lambda name, *_, **__: started.append(name))
        errors = io.StringIO()
        patch.setattr(sys, 'stderr', errors)
        code = runner_cli.main([
            '--out', str(out), '--no-record', '--hours', '1', '--set', 'current.source=hfradar',
            '--set', f'current.hfradar.path={path_spec}', *extra])
    return code, errors.getvalue(), bool(started) or out.exists()


def test_the_runner_refuses_bad_hfradar_input_before_any_node_starts(tmp_path):
    (tmp_path / 'empty').mkdir()
    _no_totals(tmp_path / 'other.nc')
    _truncated(tmp_path / 'cut.nc')
    grids = tmp_path / 'grids'
    grids.mkdir()
    _write_rucool(grids / 'a.nc', [0])
    _write_rucool(grids / 'b.nc', [1], lats=LATS + 0.01)
    gappy = tmp_path / 'gappy'
    gappy.mkdir()
    _write_rucool(gappy / 'a.nc', [0, 3])
    cases = [
        (str(grids), ['--set', 'time.start_utc=2018-03-01T00:00:00Z'], r'b.nc and a.nc are on '
         r'different grids'),
        (str(gappy), ['--hours', '3'], r'leave 10800 s of the mission'),
        (str(gappy), ['--set', 'time.start_utc=2018-03-02T00:00:00Z'], r'no time covers t_0'),
        (str(tmp_path / 'other.nc'), [], r'other.nc: holds no HF-radar totals'),
        (str(tmp_path / 'cut.nc'), [], r'cut.nc: cannot read'),
        (str(tmp_path / 'empty'), [], r'empty: the directory holds no netCDF file'),
        (str(tmp_path / 'missing'), [], r'missing: cannot read as netCDF'),
    ]
    for index, (spec, extra, message) in enumerate(cases):
        case = tmp_path / f'case{index}'
        case.mkdir()
        code, stderr, went_on = _runner_refusal(case, spec, *extra)
        assert code == 2 and not went_on, (spec, stderr)
        assert re.search(r'current\.hfradar\.path: .*' + message, stderr), (spec, stderr)
        assert 'Traceback' not in stderr


def test_the_runner_hands_its_nodes_the_data_by_absolute_path(tmp_path, monkeypatch):
    data = tmp_path / 'data'
    data.mkdir()
    for hour in range(2):
        _write_rucool(data / f'RU_MARA_{hour}.nc', [hour])
    raw = yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))
    raw['current']['source'] = 'hfradar'
    raw['current']['hfradar']['path'] = 'data'          # relative to the scenario file
    scenario = tmp_path / 'mission.yaml'
    scenario.write_text(yaml.safe_dump(raw), encoding='utf-8')
    stopped = RuntimeError('stop after the scenario is written')

    def start_node(*_, **__):
        raise stopped

    monkeypatch.setattr(runner_mission, 'start_node', start_node)
    with pytest.raises(RuntimeError, match='stop after'):
        runner_mission.run(runner_cli.parse_arguments(
            ['--scenario', str(scenario), '--out', str(tmp_path / 'run'), '--no-record',
             '--hours', '1']))
    written = yaml.safe_load((tmp_path / 'run' / 'scenario.yaml').read_text(encoding='utf-8'))
    assert written['current']['hfradar']['path'] == str(data)
