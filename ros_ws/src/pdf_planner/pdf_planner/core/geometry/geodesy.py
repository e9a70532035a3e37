"""Where W lies on the Earth: the ROI's local frame and longitudes / latitudes.

One projection for every user (the HF-radar loader, the visualizer's NavSatFix): x east and
y north [m] from the ROI's south-west corner, equirectangular about the ROI's mid latitude on
a sphere of the Earth's mean radius. Over a ROI of about a degree its scale errs by less than
0.1 %: a documented local tangent plane, without PROJ. The scenario gives the corner
(`roi.lon_west_deg`, `roi.lat_south_deg`) and the size; the east and north bounds follow from
them, and where a scenario also gives them they must agree.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
import numpy as np

from pdf_planner.core.scenario import Scenario
from pdf_planner.core.scenario.settings import RoiSettings, ScenarioError

EARTH_RADIUS_M = 6371008.8
"""Mean Earth radius (IUGG) [m]."""

METRES_PER_DEGREE = EARTH_RADIUS_M * math.pi / 180.0
"""Length of a degree of latitude on that sphere [m]."""

BOUNDS_TOLERANCE_M = 1000.0
"""roi.lon_east_deg and roi.lat_north_deg, where given, lie within this of the bounds that the
corner and the size imply [m]."""


@dataclass(frozen=True)
class GeoFrame:
    """The ROI's local frame anchored on the Earth at its south-west corner."""

    lon_west_deg: float
    lat_south_deg: float
    lat_reference_deg: float       # latitude whose parallel keeps its length

    @classmethod
    def from_roi(cls, roi: RoiSettings) -> GeoFrame:
        """The frame of the scenario's `roi` over W; ScenarioError names an east or north bound
        that disagrees with the corner and the size."""
        west, south = roi.lon_west_deg, roi.lat_south_deg
        north = south + roi.length_y_m / METRES_PER_DEGREE
        frame = cls(lon_west_deg=west, lat_south_deg=south,
                    lat_reference_deg=0.5 * (south + north))
        east, north = frame.to_geodetic_deg(np.array(roi.length_x_m), np.array(roi.length_y_m))
        implied = {'lon_east_deg': (float(east), frame.metres_per_degree_east),
                   'lat_north_deg': (float(north), METRES_PER_DEGREE)}
        for name, (bound_deg, metres_per_degree) in implied.items():
            given = getattr(roi, name)
            if given is None:
                continue
            off_m = abs(given - bound_deg) * metres_per_degree
            if off_m > BOUNDS_TOLERANCE_M:
                raise ScenarioError(
                    f'roi.{name}: {given:g} is {off_m / 1000.0:.1f} km off the bound that the '
                    f'corner ({west:g}, {south:g}) and the size {roi.length_x_m:g} x '
                    f'{roi.length_y_m:g} m imply, {bound_deg:.4f}: give that, or leave it out')
        return frame

    @property
    def metres_per_degree_east(self) -> float:
        """Length of a degree of longitude along the reference parallel [m]."""
        return METRES_PER_DEGREE * math.cos(math.radians(self.lat_reference_deg))

    def to_local_m(self, lon_deg: np.ndarray,
                   lat_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Longitudes and latitudes [deg] to local x, y [m]."""
        x_m = (np.asarray(lon_deg, dtype=float) - self.lon_west_deg) * self.metres_per_degree_east
        y_m = (np.asarray(lat_deg, dtype=float) - self.lat_south_deg) * METRES_PER_DEGREE
        return x_m, y_m

    def to_geodetic_deg(self, x_m: np.ndarray,
                        y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Local x, y [m] to longitudes and latitudes [deg] (the inverse of to_local_m)."""
        lon = self.lon_west_deg + np.asarray(x_m, dtype=float) / self.metres_per_degree_east
        lat = self.lat_south_deg + np.asarray(y_m, dtype=float) / METRES_PER_DEGREE
        return lon, lat

    def anchoring(self) -> dict[str, str]:
        """Origin, datum and projection of the local frame, as text (a bag's metadata)."""
        return {'origin_lon_deg': f'{self.lon_west_deg:.6f}',
                'origin_lat_deg': f'{self.lat_south_deg:.6f}',
                'datum': f'WGS 84 latitudes and longitudes on a sphere of the mean radius '
                         f'{EARTH_RADIUS_M:.1f} m',
                'projection': f'equirectangular about latitude {self.lat_reference_deg:.6f}; '
                              'frame map: x east, y north [m] from the origin, the south-west '
                              'corner of W'}


def scenario_anchoring(scenario: Scenario) -> dict[str, str]:
    """Where and when the scenario's mission lies on the Earth: the frame's anchoring and the
    UTC time of t_0 (ISO 8601, '' where the scenario gives none)."""
    frame = GeoFrame.from_roi(scenario.settings.roi)
    start = scenario.time.start_utc
    return {**frame.anchoring(),
            'start_utc': '' if start is None else start.isoformat().replace('+00:00', 'Z')}
