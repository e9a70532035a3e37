"""W on the Earth: the ROI's local frame, its inverse, and the bounds a scenario may give."""
from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from pdf_planner.core.geometry.geodesy import GeoFrame, scenario_anchoring
from pdf_planner.core.scenario import (ScenarioError, default_scenario_path, load_scenario,
                                       scenario_from_mapping)
from pdf_planner.core.scenario.settings import RoiSettings
from pdf_planner.core.simulation.validation import validate_mission

SIZE = {'length_x_m': 90000.0, 'length_y_m': 82510.0}
CORNER = {'lon_west_deg': -74.1, 'lat_south_deg': 38.6}


def roi(**fields):
    """The paper's W with its corner, changed by fields."""
    return RoiSettings(**{**SIZE, **CORNER, **fields})


def haversine_m(lon1, lat1, lon2, lat2):
    p1, p2 = math.radians(lat1), math.radians(lat2)
    a = (math.sin((p2 - p1) / 2) ** 2
         + math.cos(p1) * math.cos(p2) * math.sin(math.radians(lon2 - lon1) / 2) ** 2)
    return 2 * 6371008.8 * math.asin(math.sqrt(a))


def test_the_frame_keeps_great_circle_distances_over_w_and_inverts_exactly():
    frame = GeoFrame.from_roi(roi())
    lon, lat = frame.to_geodetic_deg(np.array([0.0, 90000.0]), np.array([0.0, 82510.0]))
    np.testing.assert_allclose([lon[0], lat[0]], [-74.1, 38.6], atol=1e-12)
    assert (lon[1], lat[1]) == pytest.approx((-73.0589, 39.3420), abs=1e-4)
    assert haversine_m(lon[0], lat[0], lon[0], lat[1]) == pytest.approx(82510.0, rel=1e-9)
    middle = frame.lat_reference_deg
    assert haversine_m(lon[0], middle, lon[1], middle) == pytest.approx(90000.0, rel=2e-4)
    points = np.random.default_rng(2).uniform([0.0, 0.0], [90000.0, 82510.0], size=(50, 2))
    back = frame.to_local_m(*frame.to_geodetic_deg(points[:, 0], points[:, 1]))
    np.testing.assert_allclose(np.column_stack(back), points, atol=1e-6)


def test_bounds_that_disagree_with_the_size_are_refused_and_agreeing_ones_kept():
    GeoFrame.from_roi(roi(lon_east_deg=-73.0589, lat_north_deg=39.342))
    with pytest.raises(ScenarioError, match=r'roi.lon_east_deg: -72.7 is 31.0 km off .* '
                       r'imply, -73.0589'):
        GeoFrame.from_roi(roi(lon_east_deg=-72.7))
    with pytest.raises(ScenarioError, match=r'roi.lat_north_deg: 39.5 is 17.6 km off'):
        GeoFrame.from_roi(roi(lat_north_deg=39.5))
    with pytest.raises(ScenarioError, match='lat_south_deg: must be <= 89'):
        roi(lat_south_deg=95.0)


def test_the_packaged_scenario_is_anchored_and_a_box_of_another_size_is_refused():
    scenario = load_scenario(default_scenario_path())
    frame = GeoFrame.from_roi(scenario.settings.roi)
    assert (frame.lon_west_deg, frame.lat_south_deg) == (-74.1, 38.6)
    raw = copy.deepcopy(dict(scenario.raw))
    raw['roi']['lon_east_deg'] = -72.7            # the paper's box: 120.9 km wide
    with pytest.raises(ScenarioError, match='roi.lon_east_deg'):
        validate_mission(scenario_from_mapping(raw))


def test_the_anchoring_names_origin_datum_projection_and_start():
    raw = copy.deepcopy(load_scenario(default_scenario_path()).raw)
    raw['time']['start_utc'] = '2012-06-01T00:30:00Z'
    anchoring = scenario_anchoring(scenario_from_mapping(raw))
    assert (anchoring['origin_lon_deg'], anchoring['origin_lat_deg']) == ('-74.100000',
                                                                          '38.600000')
    assert 'WGS 84' in anchoring['datum'] and '6371008.8' in anchoring['datum']
    assert anchoring['projection'].startswith('equirectangular about latitude 38.97')
    assert anchoring['start_utc'] == '2012-06-01T00:30:00Z'
    assert scenario_anchoring(load_scenario(default_scenario_path()))['start_utc'] == ''
