"""Ground-truth ocean currents felt by the simulated AUVs: synthetic shelf flow or HF radar."""
from __future__ import annotations

import math
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Mapping, Protocol, Sequence

import numpy as np

from pdf_planner.core.geodesy import GeoFrame
from pdf_planner.core.scenario import (Roi, Scenario, ScenarioError, as_float, as_int, require)

M2_PERIOD_S = 12.4206012 * 3600.0   # principal lunar semi-diurnal tide


class OceanField(Protocol):
    """Anything that gives the current velocity v(x, y, t) in the local ROI frame."""

    def velocity(self, points: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """Current [m/s] (N, 2) at points (N, 2) [m] and times t [s] (scalar or (N,))."""

    def describe(self) -> str:
        """One line naming the data source (goes into the model's metadata)."""


def points_and_times(points: np.ndarray, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate the velocity() arguments: (N, 2) points and a scalar or (N,) time array."""
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2:
        raise ValueError(f'points: expected shape (N, 2), got {points.shape}')
    times = np.asarray(t, dtype=float)
    if times.ndim not in (0, 1) or (times.ndim == 1 and len(times) != len(points)):
        raise ValueError(f't: expected a scalar or shape ({len(points)},), got {times.shape}')
    return points, times


@dataclass(frozen=True)
class ShelfFlowParams:
    """Parameters of the synthetic shelf flow (scenario `current.synthetic`)."""

    mean_speed_mps: float = 0.27       # along-shelf current at the ROI centre
    mean_heading_deg: float = 215.0    # direction it flows toward, clockwise from north
    mean_shear_fraction: float = 0.15  # along-shelf speed grows offshore by up to this fraction
    tide_major_mps: float = 0.08       # M2 tidal-ellipse semi-major axis
    tide_minor_mps: float = 0.03       # semi-minor axis (counter-clockwise rotation if > 0)
    tide_heading_deg: float = 125.0    # direction of the major axis, clockwise from north
    tide_period_s: float = M2_PERIOD_S
    eddy_count: int = 3
    eddy_speed_mps: float = 0.06       # peak swirl speed of the largest eddy
    eddy_radius_m: float = 18000.0     # radius of peak swirl
    eddy_drift_mps: float = 0.05       # eddies drift down-shelf at this speed

    @classmethod
    def from_section(cls, section: Mapping[str, Any]) -> ShelfFlowParams:
        """Validate the scenario's `current.synthetic` mapping; missing keys keep the defaults."""
        where = 'current.synthetic'
        if not isinstance(section, Mapping):
            raise ScenarioError(f'{where}: expected a mapping, got {type(section).__name__}')
        known = cls.__dataclass_fields__
        unknown = sorted(set(section) - set(known))
        if unknown:
            raise ScenarioError(f'{where}.{unknown[0]}: unknown field')
        values: dict[str, Any] = {}
        for key, value in section.items():
            field = f'{where}.{key}'
            if key == 'eddy_count':
                values[key] = as_int(value, field, minimum=0)
            elif key in ('tide_period_s', 'eddy_radius_m'):
                values[key] = as_float(value, field, strictly_positive=True)
            elif key.endswith('_deg') or key in ('mean_shear_fraction', 'tide_minor_mps'):
                values[key] = as_float(value, field)
            else:
                values[key] = as_float(value, field, minimum=0.0)
        return cls(**values)


def _unit_toward(heading_deg: float) -> np.ndarray:
    """Unit vector (east, north) of a direction given clockwise from north."""
    heading = math.radians(heading_deg)
    return np.array([math.sin(heading), math.cos(heading)])


class SyntheticShelfOcean:
    """A plausible shelf flow: along-shelf mean current + M2 tidal ellipse + drifting eddies.

    The mean current flows toward mean_heading_deg and strengthens offshore (to its left when
    facing down-shelf on the US East Coast) with a tanh profile, the tide is spatially uniform,
    and each eddy is a Gaussian vortex u_theta(r) = V (r / R) exp((1 - r^2 / R^2) / 2), peaking
    at V for r = R. The three parts are divergence-free. Eddy centres, senses, sizes and the
    tidal phase are drawn from the seed, so the field is deterministic.
    """

    def __init__(self, *, length_x_m: float, length_y_m: float, seed: int,
                 params: ShelfFlowParams | None = None) -> None:
        self.params = params or ShelfFlowParams()
        self.seed = int(seed)
        p = self.params
        rng = np.random.default_rng(self.seed)
        self._centre = np.array([0.5 * length_x_m, 0.5 * length_y_m])
        self._along = _unit_toward(p.mean_heading_deg)
        self._cross = np.array([-self._along[1], self._along[0]])  # offshore, left of along
        half_width_m = 0.5 * (abs(self._cross[0]) * length_x_m + abs(self._cross[1]) * length_y_m)
        self._inv_half_width = 1.0 / half_width_m
        self._omega = 2.0 * math.pi / p.tide_period_s
        self._tide_phase = float(rng.uniform(0.0, 2.0 * math.pi))
        major = _unit_toward(p.tide_heading_deg)
        self._tide_major = p.tide_major_mps * major
        self._tide_minor = p.tide_minor_mps * np.array([-major[1], major[0]])
        self._eddy_start, radii = self._place_eddies(rng, length_x_m, length_y_m)
        senses = rng.choice([-1.0, 1.0], size=p.eddy_count)
        speeds = p.eddy_speed_mps * rng.uniform(0.7, 1.0, size=p.eddy_count)
        self._eddy_gain = senses * speeds / radii   # u = gain * (-dy, dx) * exp(0.5 - r^2 / R^2)
        self._eddy_half_inv_r2 = 0.5 / radii ** 2
        self._eddy_drift = p.eddy_drift_mps * self._along

    def _place_eddies(self, rng: np.random.Generator, length_x_m: float,
                      length_y_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Eddy centres in W, 2.5 nominal radii apart when they fit, and their radii."""
        p = self.params
        radii = p.eddy_radius_m * rng.uniform(0.8, 1.2, size=p.eddy_count)
        low = np.minimum([0.5 * p.eddy_radius_m] * 2, [0.5 * length_x_m, 0.5 * length_y_m])
        high = np.array([length_x_m, length_y_m]) - low
        centres: list[np.ndarray] = []
        for _ in range(1000):
            if len(centres) == p.eddy_count:
                break
            candidate = rng.uniform(low, high)
            if all(np.hypot(*(candidate - c)) >= 2.5 * p.eddy_radius_m for c in centres):
                centres.append(candidate)
        while len(centres) < p.eddy_count:
            centres.append(rng.uniform(low, high))
        return np.array(centres).reshape(p.eddy_count, 2), radii

    def describe(self) -> str:
        """Data-source line for model metadata."""
        return f'synthetic shelf flow, seed {self.seed}, {self.params}'

    def velocity(self, points: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """Current [m/s] (N, 2) at points (N, 2) [m] at times t [s], scalar or (N,)."""
        points, times = points_and_times(points, t)
        p = self.params
        offshore = (points - self._centre) @ self._cross
        speed = p.mean_speed_mps * (
            1.0 + p.mean_shear_fraction * np.tanh(offshore * self._inv_half_width))
        result = speed[:, None] * self._along
        phase = self._omega * times - self._tide_phase
        if times.ndim == 0:
            result += math.cos(phase) * self._tide_major + math.sin(phase) * self._tide_minor
            centres = self._eddy_start + float(times) * self._eddy_drift
        else:
            result += (np.cos(phase)[:, None] * self._tide_major
                       + np.sin(phase)[:, None] * self._tide_minor)
            centres = self._eddy_start + times[:, None, None] * self._eddy_drift
        offset = points[:, None, :] - centres                          # (N, K, 2)
        weight = self._eddy_gain * np.exp(
            0.5 - (offset * offset).sum(axis=2) * self._eddy_half_inv_r2)
        swirl = np.einsum('nk,nki->ni', weight, offset)
        result[:, 0] -= swirl[:, 1]
        result[:, 1] += swirl[:, 0]
        return result


class GriddedOcean:
    """Currents on a regular x-y grid at increasing times, trilinearly interpolated.

    Queries outside the grid or its time span take the nearest edge value.
    """

    def __init__(self, *, x_m: np.ndarray, y_m: np.ndarray, t_s: np.ndarray, u_mps: np.ndarray,
                 v_mps: np.ndarray, source: str) -> None:
        self.x_m, self.y_m, self.t_s = (np.asarray(a, dtype=float) for a in (x_m, y_m, t_s))
        for name, axis in (('x_m', self.x_m), ('y_m', self.y_m)):
            step = (axis[-1] - axis[0]) / max(len(axis) - 1, 1) if axis.ndim == 1 else 0.0
            if len(axis) < 2 or step <= 0.0 or np.abs(np.diff(axis) - step).max() > 1e-3 * step:
                raise ValueError(f'{name}: expected an increasing uniform axis of >= 2 values')
        if self.t_s.ndim != 1 or len(self.t_s) < 1 or np.any(np.diff(self.t_s) <= 0.0):
            raise ValueError('t_s: expected strictly increasing times')
        shape = (len(self.t_s), len(self.y_m), len(self.x_m))
        self._uv = np.stack([np.asarray(u_mps, dtype=float), np.asarray(v_mps, dtype=float)],
                            axis=-1)
        if self._uv.shape != shape + (2,) or not np.all(np.isfinite(self._uv)):
            raise ValueError(f'u_mps, v_mps: expected finite arrays of shape {shape}')
        self._source = source
        self._dx = (self.x_m[-1] - self.x_m[0]) / (len(self.x_m) - 1)
        self._dy = (self.y_m[-1] - self.y_m[0]) / (len(self.y_m) - 1)

    @property
    def time_span_s(self) -> tuple[float, float]:
        """First and last data time [s]."""
        return float(self.t_s[0]), float(self.t_s[-1])

    def describe(self) -> str:
        """Data-source line for model metadata."""
        return self._source

    def velocity(self, points: np.ndarray, t: float | np.ndarray) -> np.ndarray:
        """Current [m/s] (N, 2) at points (N, 2) [m] at times t [s], scalar or (N,)."""
        points, times = points_and_times(points, t)
        times = np.broadcast_to(times, (len(points),))
        ix, fx = self._cell(points[:, 0], self.x_m[0], self._dx, len(self.x_m))
        iy, fy = self._cell(points[:, 1], self.y_m[0], self._dy, len(self.y_m))
        if len(self.t_s) == 1:
            it = np.zeros(len(points), dtype=int)
            ft = np.zeros(len(points))
            it_next = it
        else:
            clipped = np.clip(times, self.t_s[0], self.t_s[-1])
            it = np.clip(np.searchsorted(self.t_s, clipped, side='right') - 1, 0,
                         len(self.t_s) - 2)
            ft = (clipped - self.t_s[it]) / (self.t_s[it + 1] - self.t_s[it])
            it_next = it + 1
        result = np.zeros((len(points), 2))
        for layer, weight_t in ((it, 1.0 - ft), (it_next, ft)):
            for row, weight_y in ((iy, 1.0 - fy), (iy + 1, fy)):
                for col, weight_x in ((ix, 1.0 - fx), (ix + 1, fx)):
                    result += (weight_t * weight_y * weight_x)[:, None] * self._uv[layer, row, col]
        return result

    @staticmethod
    def _cell(coord: np.ndarray, origin: float, step: float,
              count: int) -> tuple[np.ndarray, np.ndarray]:
        """Lower cell index and fraction along one uniform axis, clamped to the grid."""
        position = np.clip((coord - origin) / step, 0.0, count - 1.0)
        index = np.minimum(position.astype(int), count - 2)
        return index, position - index


def _fill_nearest(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Replace the invalid cells of a 2-D field with their nearest valid neighbour's value."""
    from scipy.ndimage import distance_transform_edt
    _, (rows, cols) = distance_transform_edt(~valid, return_indices=True)
    return values[rows, cols]


SPEED_UNITS = {'m s-1': 1.0, 'm/s': 1.0, 'm.s-1': 1.0, 'meter second-1': 1.0,
               'meters/second': 1.0, 'meters second-1': 1.0, 'cm s-1': 0.01, 'cm/s': 0.01,
               'cm.s-1': 0.01, 'centimeter second-1': 0.01, 'centimeters/second': 0.01}
"""Units of u and v an HF-radar file may give, and their factor to m/s."""

HFRADAR_VARIABLES = {'time': ('time', 'time'), 'lat': ('lat', 'latitude', 'latitude'),
                     'lon': ('lon', 'longitude', 'longitude'),
                     'u': ('u', 'water_u', 'eastward_sea_water_velocity'),
                     'v': ('v', 'water_v', 'northward_sea_water_velocity')}
"""For each role: the names tried (HFRNet's, then ERDDAP's), and last the CF standard_name
looked for among the variables."""

MAX_FILL_M = 10000.0
"""Default current.hfradar.max_fill_m: nearest-cell filling spreads a value no farther; a cell
farther from every valid one is unknown, its current zero."""

MIN_KNOWN_FRACTION = 0.5
"""Default current.hfradar.min_known_fraction: a time is used only if this share of W's cells
lies within max_fill_m of a valid cell."""

MAX_TIME_GAP_S = 3600.0
"""Default current.hfradar.max_time_gap_s: the longest stretch of the mission without a time
kept (HF-radar totals come hourly)."""


def _variable(dataset: Any, role: str, path: str) -> Any:
    """The variable of dataset that plays role (HFRADAR_VARIABLES)."""
    *names, standard_name = HFRADAR_VARIABLES[role]
    for name in names:
        if name in dataset.variables:
            return dataset.variables[name]
    for variable in dataset.variables.values():
        if getattr(variable, 'standard_name', None) == standard_name:
            return variable
    raise ValueError(f'{path}: no variable for {role} (tried {", ".join(names)} and '
                     f'standard_name {standard_name})')


def _speed_factor(variable: Any, path: str) -> float:
    """The factor that takes a velocity variable to m/s, from its units attribute."""
    units = getattr(variable, 'units', None)
    if units is None:
        raise ValueError(f'{path}: {variable.name} has no units attribute; give it one of '
                         f'{sorted(set(SPEED_UNITS))}')
    factor = SPEED_UNITS.get(' '.join(str(units).split()))
    if factor is None:
        raise ValueError(f'{path}: {variable.name} is in {units!r}; expected one of '
                         f'{sorted(set(SPEED_UNITS))}')
    return factor


def load_hfradar(path: str | Path, *, frame: GeoFrame, roi: Roi,
                 gdop_max: float | None = None, start_time: datetime | None = None,
                 max_fill_m: float = MAX_FILL_M, min_known_fraction: float = MIN_KNOWN_FRACTION,
                 mission_s: tuple[float, float] | None = None,
                 max_time_gap_s: float = MAX_TIME_GAP_S) -> GriddedOcean:
    """Load HF-radar surface-current totals over W: the IOOS HFRNet CF netCDF layout, ERDDAP's
    names (latitude, longitude, water_u, water_v) or CF standard names; a local file or an
    OPeNDAP URL.

    Reads time, latitude, longitude and u, v (time, lat, lon) with their scale_factor,
    _FillValue and units (m/s or cm/s); longitudes in 0..360 are taken as -180..180. Masks the
    cells whose geometric dilution of precision sqrt(DOPx^2 + DOPy^2) exceeds gdop_max when
    DOPx/DOPy are present. Masked cells are filled from the nearest valid cell of the same
    time if one lies within max_fill_m, else the current there is unknown and taken as zero
    (the share said in describe()); a time with less than min_known_fraction of W known is
    dropped. Time 0 is start_time (UTC), or the file's first time; with mission_s = (t_0, t_f),
    the times kept must leave no stretch of it longer than max_time_gap_s.

    Raises:
        ValueError: naming the file and what is wrong: unreadable, a variable missing, units
            unknown, a grid that does not cover W, no time known enough, the mission not
            covered in time.
    """
    import netCDF4
    name = str(path)
    try:
        dataset = netCDF4.Dataset(name)
    except OSError as error:
        raise ValueError(f'{name}: cannot read as netCDF ({error})') from None
    with dataset:
        dataset.set_auto_maskandscale(True)
        variables = {role: _variable(dataset, role, name) for role in HFRADAR_VARIABLES}
        lat = np.asarray(variables['lat'][:], dtype=float)
        lon = (np.asarray(variables['lon'][:], dtype=float) + 180.0) % 360.0 - 180.0
        time_var = variables['time']
        dates = netCDF4.num2date(time_var[:], time_var.units,
                                 getattr(time_var, 'calendar', 'standard'),
                                 only_use_cftime_datetimes=False, only_use_python_datetimes=True)
        fields = {role: _masked(variables[role][:]) * _speed_factor(variables[role], name)
                  for role in ('u', 'v')}
        valid = ~(np.isnan(fields['u']) | np.isnan(fields['v']))
        if gdop_max is not None and 'DOPx' in dataset.variables and 'DOPy' in dataset.variables:
            gdop = np.hypot(_masked(dataset.variables['DOPx'][:]),
                            _masked(dataset.variables['DOPy'][:]))
            valid &= ~(gdop > gdop_max) & ~np.isnan(gdop)
    shape = (len(dates), len(lat), len(lon))
    if fields['u'].shape != shape:
        raise ValueError(f'{name}: u has shape {fields["u"].shape}, expected (time, lat, lon) '
                         f'{shape}')
    lat_order, lon_order = np.argsort(lat), np.argsort(lon)
    x_m, _ = frame.to_local_m(lon[lon_order], np.full(len(lon), frame.lat_south_deg))
    _, y_m = frame.to_local_m(np.full(len(lat), frame.lon_west_deg), lat[lat_order])
    _check_covers(x_m, y_m, roi, frame, name)
    stamps = np.array([_utc(d).timestamp() for d in np.atleast_1d(dates)])
    origin = _utc(start_time).timestamp() if start_time is not None else float(stamps[0])
    inside = np.ix_((y_m >= 0.0) & (y_m <= roi.length_y_m), (x_m >= 0.0) & (x_m <= roi.length_x_m))
    cell_m = (float(np.median(np.diff(y_m))), float(np.median(np.diff(x_m))))
    kept, u_layers, v_layers, valid_inside, unknown_inside = [], [], [], [], []
    best_known = 0.0
    for index in range(len(stamps)):
        mask = valid[index][np.ix_(lat_order, lon_order)]
        if not mask.any():
            continue
        unknown = _fill_distance_m(mask, cell_m) > max_fill_m
        known = 1.0 - float(unknown[inside].mean())
        best_known = max(best_known, known)
        if known < min_known_fraction:
            continue
        kept.append(index)
        valid_inside.append(mask[inside].mean())
        unknown_inside.append(1.0 - known)
        for role, layers in (('u', u_layers), ('v', v_layers)):
            layer = _fill_nearest(fields[role][index][np.ix_(lat_order, lon_order)], mask)
            layer[unknown] = 0.0
            layers.append(layer)
    if not kept:
        best_valid = max(float(valid[index][np.ix_(lat_order, lon_order)][inside].mean())
                         for index in range(len(stamps)))
        raise ValueError(f'{name}: no time has {100.0 * min_known_fraction:.0f} % of W within '
                         f'{max_fill_m:g} m of a valid cell (gdop_max={gdop_max}; at best '
                         f'{100.0 * best_known:.0f} % of W is, and {100.0 * best_valid:.0f} % of '
                         'the cells over W are valid)')
    t_s = stamps[kept] - origin
    if mission_s is not None:
        _check_time_coverage(t_s, mission_s, max_time_gap_s, name)
    return GriddedOcean(x_m=x_m, y_m=y_m, t_s=t_s, u_mps=np.array(u_layers),
                        v_mps=np.array(v_layers),
                        source=f'HF radar {Path(name).name}, gdop_max {gdop_max}, '
                               f'{100.0 * np.mean(valid_inside):.0f} % valid cells over W, '
                               f'{len(kept)} of {len(stamps)} times, up to '
                               f'{100.0 * max(unknown_inside):.0f} % of W farther than '
                               f'{max_fill_m:g} m from data (current zero there)')


def _check_time_coverage(t_s: np.ndarray, mission_s: tuple[float, float], max_gap_s: float,
                         name: str) -> None:
    """Refuse times that leave a stretch of the mission [t_0, t_f] longer than max_gap_s."""
    start_s, end_s = mission_s
    edges = np.unique(np.concatenate([[start_s], np.clip(t_s, start_s, end_s), [end_s]]))
    gaps = np.diff(edges)
    widest = int(np.argmax(gaps))
    if gaps[widest] > max_gap_s:
        raise ValueError(f'{name}: its times kept ({t_s[0]:g}..{t_s[-1]:g} s of mission time, '
                         f'{len(t_s)} of them) leave {gaps[widest]:g} s of the mission '
                         f'{start_s:g}..{end_s:g} s without data, from {edges[widest]:g} s '
                         f'(current.hfradar.max_time_gap_s: {max_gap_s:g})')


def _check_covers(x_m: np.ndarray, y_m: np.ndarray, roi: Roi, frame: GeoFrame,
                  name: str) -> None:
    """Refuse a grid that does not cover W (to within one of its cells)."""
    cell_x = float(np.median(np.diff(x_m))) if len(x_m) > 1 else 0.0
    cell_y = float(np.median(np.diff(y_m))) if len(y_m) > 1 else 0.0
    if (x_m[0] > cell_x or x_m[-1] < roi.length_x_m - cell_x
            or y_m[0] > cell_y or y_m[-1] < roi.length_y_m - cell_y):
        lon, lat = frame.to_geodetic_deg(np.array([x_m[0], x_m[-1]]), np.array([y_m[0], y_m[-1]]))
        east, north = frame.to_geodetic_deg(roi.length_x_m, roi.length_y_m)
        raise ValueError(
            f'{name}: the grid spans lon {lon[0]:.3f}..{lon[1]:.3f}, lat {lat[0]:.3f}..'
            f'{lat[1]:.3f}, which does not cover W (lon {frame.lon_west_deg:g}..{east:.3f}, lat '
            f'{frame.lat_south_deg:g}..{north:.3f})')


def _fill_distance_m(valid: np.ndarray, cell_m: tuple[float, float]) -> np.ndarray:
    """Distance [m] from every cell to the nearest valid one (cells cell_m = (dy, dx) apart)."""
    from scipy.ndimage import distance_transform_edt
    return distance_transform_edt(~valid, sampling=cell_m)


def _masked(values: Any) -> np.ndarray:
    """A netCDF (masked) array as float with NaN where masked."""
    return np.ma.filled(np.ma.asarray(values, dtype=float), np.nan)


def _utc(moment: datetime) -> datetime:
    """A datetime with UTC assumed when it is naive."""
    return moment if moment.tzinfo is not None else moment.replace(tzinfo=timezone.utc)


def ocean_from_scenario(scenario: Scenario) -> OceanField:
    """The ground-truth ocean named by the scenario's `current` section."""
    section = scenario.section('current')
    source = require(section, 'source', 'current')
    if source == 'synthetic':
        return SyntheticShelfOcean(
            length_x_m=scenario.roi.length_x_m, length_y_m=scenario.roi.length_y_m,
            seed=scenario.seed,
            params=ShelfFlowParams.from_section(section.get('synthetic') or {}))
    if source == 'hfradar':
        hfradar = require(section, 'hfradar', 'current')
        path = require(hfradar, 'path', 'current.hfradar')
        if not isinstance(path, str) or not path:
            raise ScenarioError(f'current.hfradar.path: expected a file path, got {path!r}')
        if scenario.source_path is not None and '://' not in path:      # not a URL
            path = str(scenario.source_path.parent / Path(path).expanduser())
        gdop = hfradar.get('gdop_max')
        try:
            return load_hfradar(
                path, frame=GeoFrame.from_roi(scenario.section('roi'), scenario.roi),
                roi=scenario.roi, gdop_max=None if gdop is None else as_float(
                    gdop, 'current.hfradar.gdop_max', strictly_positive=True),
                start_time=scenario.time.start_utc, max_fill_m=as_float(
                    hfradar.get('max_fill_m', MAX_FILL_M), 'current.hfradar.max_fill_m',
                    strictly_positive=True),
                min_known_fraction=as_float(
                    hfradar.get('min_known_fraction', MIN_KNOWN_FRACTION),
                    'current.hfradar.min_known_fraction', minimum=0.0, maximum=1.0),
                mission_s=(scenario.time.start_s, scenario.time.end_s),
                max_time_gap_s=as_float(hfradar.get('max_time_gap_s', MAX_TIME_GAP_S),
                                        'current.hfradar.max_time_gap_s',
                                        strictly_positive=True))
        except ValueError as error:
            if isinstance(error, ScenarioError):
                raise
            raise ScenarioError(f'current.hfradar.path: {error}') from None
    raise ScenarioError(f'current.source: expected synthetic or hfradar, got {source!r}')


def sample_grid(field: OceanField, *, length_x_m: float, length_y_m: float,
                grid: Sequence[int], times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Sample a field on a grid x times (a forecast): inputs (N, 3) [x, y, t], targets (N, 2)."""
    nx, ny = (int(n) for n in grid)
    if nx < 2 or ny < 2:
        raise ValueError(f'grid: expected at least 2 x 2 points, got {grid}')
    xs, ys = np.meshgrid(np.linspace(0.0, length_x_m, nx), np.linspace(0.0, length_y_m, ny))
    plane = np.column_stack([xs.ravel(), ys.ravel()])
    inputs, targets = [], []
    for time_s in np.asarray(times_s, dtype=float):
        inputs.append(np.column_stack([plane, np.full(len(plane), time_s)]))
        targets.append(field.velocity(plane, time_s))
    return np.concatenate(inputs), np.concatenate(targets)
