"""HF-radar surface-current totals as they are published (Rutgers COOL / MARACOOS, IOOS HFRNet,
ERDDAP): one file, a directory, a glob or a list of files, or an OPeNDAP URL, read with xarray
and cf_xarray, merged into one time series and gridded over W as the simulated ocean (Sec. V
trains eq. 20 on such CODAR totals)."""
from __future__ import annotations

import glob
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from pdf_planner.core.geometry.geodesy import GeoFrame
from pdf_planner.core.ocean.field import GriddedOcean
from pdf_planner.core.scenario import Roi
from pdf_planner.core.scenario.settings import HfRadarSettings

SPEED_UNITS = {'m s-1': 1.0, 'm/s': 1.0, 'm.s-1': 1.0, 'meter second-1': 1.0,
               'meters/second': 1.0, 'meters second-1': 1.0, 'cm s-1': 0.01, 'cm/s': 0.01,
               'cm.s-1': 0.01, 'centimeter second-1': 0.01, 'centimeters/second': 0.01}
"""Units of u and v (after scale_factor and add_offset) a totals file may give, and their
factor to m/s."""

VARIABLES = {
    'time': (('time',), ('time',)),
    'lat': (('lat', 'latitude'), ('latitude',)),
    'lon': (('lon', 'longitude'), ('longitude',)),
    'u': (('u', 'water_u'),
          ('surface_eastward_sea_water_velocity', 'eastward_sea_water_velocity')),
    'v': (('v', 'water_v'),
          ('surface_northward_sea_water_velocity', 'northward_sea_water_velocity')),
}
"""For each role: the variable names tried (HFRNet's and RU COOL's, then ERDDAP's), then the CF
standard names looked up with cf_xarray."""

UNCERTAINTY_VARIABLES = ('u_err', 'v_err')
"""RU COOL's optimal-interpolation uncertainties: <(u_hat - u)^2> / <u^2>, normalized by the
signal variance (their long_name)."""

GDOP_VARIABLES = ('DOPx', 'DOPy')
"""HFRNet's geometric dilution of precision of the unweighted least-squares totals."""

DEFAULTS = HfRadarSettings()
"""current.hfradar's defaults (core.settings): max_uncertainty 0.6 is Rutgers' own threshold,
the MARACOOS totals saying "velocity measurements with u_err values over 0.6 are of
questionable quality" (u_err's comment) and flagging them in QARTOD test qc306 ("OI
Uncertainty Threshold [OIuncert Uerr 0.6]")."""

NETCDF_SUFFIXES = ('.nc', '.nc4', '.cdf', '.netcdf')
"""Files a directory given as current.hfradar.path contributes."""

GRID_TOLERANCE_DEG = 1e-6
"""Two files are on the same grid when their latitudes and longitudes agree to this (0.1 m)."""

REAL_CALENDARS = ('standard', 'gregorian', 'proleptic_gregorian')


@dataclass(frozen=True)
class Totals:
    """Surface-current totals on one lat-lon grid: (time, lat, lon) arrays, u and v in m/s
    with NaN where a cell is not valid."""

    times_s: np.ndarray        # (T,) POSIX seconds (UTC), increasing
    lat_deg: np.ndarray        # (ny,)
    lon_deg: np.ndarray        # (nx,) in -180..180
    u_mps: np.ndarray          # (T, ny, nx)
    v_mps: np.ndarray          # (T, ny, nx)
    valid: np.ndarray          # (T, ny, nx) bool: a measured cell that passed every mask
    origins: tuple[str, ...]   # (T,) the file each time came from

    @property
    def files(self) -> list[str]:
        """The files the times came from, in time order, each once."""
        return list(dict.fromkeys(self.origins))


def resolve_sources(spec: Any, base_dir: Path | None = None) -> list[str]:
    """The files (or the one URL) current.hfradar.path names: a file, a directory (its netCDF
    files), a glob, or a list of these; relative paths are relative to base_dir.

    Raises:
        ValueError: naming the path: not a string or list of strings, an empty or unreadable
            directory, a glob that matches nothing.
    """
    items = [str(item) if isinstance(item, Path) else item
             for item in (spec if isinstance(spec, (list, tuple)) else [spec])]
    if not items or not all(isinstance(item, str) and item for item in items):
        raise ValueError(f'expected a file, directory, glob or URL, or a list of them, got '
                         f'{spec!r}')
    sources: list[str] = []
    for item in items:
        if '://' in item:                        # OPeNDAP / THREDDS: netCDF reads it
            sources.append(item)
            continue
        path = Path(item).expanduser()
        if base_dir is not None and not path.is_absolute():
            path = base_dir / path
        if glob.has_magic(str(path)):
            matches = sorted(match for match in glob.glob(str(path)) if Path(match).is_file())
            if not matches:
                raise ValueError(f'{path}: the pattern matches no file')
            sources.extend(matches)
        elif path.is_dir():
            try:
                entries = sorted(str(entry) for entry in path.iterdir()
                                 if entry.is_file() and entry.suffix.lower() in NETCDF_SUFFIXES)
            except OSError as error:
                raise ValueError(f'{path}: cannot list the directory ({error.strerror})') from None
            if not entries:
                raise ValueError(f'{path}: the directory holds no netCDF file '
                                 f'({", ".join(NETCDF_SUFFIXES)})')
            sources.extend(entries)
        else:
            sources.append(str(path))
    return sources


def anchored_paths(spec: Any, base_dir: Path) -> Any:
    """current.hfradar.path with its relative local paths made absolute against base_dir (the
    scenario's directory), so that a copy of the scenario elsewhere names the same data; URLs
    and anything that is not a path are left as they are."""
    if isinstance(spec, (list, tuple)):
        return [anchored_paths(item, base_dir) for item in spec]
    if not isinstance(spec, str) or not spec or '://' in spec:
        return spec
    path = Path(spec).expanduser()
    return str(path if path.is_absolute() else (base_dir / path).absolute())


def read_totals(source: str, *, gdop_max: float | None,
                max_uncertainty: float | None) -> Totals:
    """Read one totals file (or URL) as published, with no edits by hand.

    u and v may have any singleton axis besides time, lat and lon (RU COOL's one-level depth
    z); they are unpacked (scale_factor, add_offset), masked (_FillValue, valid_min/valid_max
    or valid_range, in packed units as CF has it) and taken to m/s from their units. Time is
    any CF "UNITS since EPOCH" of a real-world calendar. Where present, RU COOL's u_err/v_err
    above max_uncertainty and HFRNet's sqrt(DOPx^2 + DOPy^2) above gdop_max mask a cell.

    Raises:
        ValueError: naming the file and the reason: unreadable or truncated, no HF-radar
            totals in it, an axis that cannot be dropped, unknown units, times that are not
            dates.
    """
    import xarray
    import cf_xarray  # noqa: F401  (registers the .cf accessor)
    try:
        dataset = xarray.open_dataset(source, engine='netcdf4', mask_and_scale=True,
                                      decode_times=True, cache=False)
    except Exception as error:   # netCDF/HDF5 and the decoders raise many kinds on a bad file
        raise ValueError(f'{source}: cannot read as netCDF ({_reason(error)})') from None
    with dataset:
        try:
            return _totals_of(dataset, source, gdop_max=gdop_max,
                              max_uncertainty=max_uncertainty)
        except ValueError:
            raise
        except Exception as error:       # a truncated file fails when its data are read
            raise ValueError(f'{source}: cannot read its data ({_reason(error)})') from None


def _reason(error: BaseException) -> str:
    """An exception as a short reason for a message."""
    return f'{type(error).__name__}: {error}'.strip().rstrip(':')


def _variable(dataset: Any, role: str, source: str) -> Any:
    """The variable of dataset that plays role (VARIABLES): by name, then by standard name."""
    names, standard_names = VARIABLES[role]
    for name in names:
        if name in dataset.variables:
            return dataset[name]
    by_standard_name = dataset.cf.standard_names
    for standard_name in standard_names:
        if by_standard_name.get(standard_name):
            return dataset[by_standard_name[standard_name][0]]
    raise ValueError(f'{source}: holds no HF-radar totals: no variable for {role} (tried '
                     f'{", ".join(names)} and standard_name {" or ".join(standard_names)})')


def _totals_of(dataset: Any, source: str, *, gdop_max: float | None,
               max_uncertainty: float | None) -> Totals:
    """The Totals of an open dataset (read_totals)."""
    lat, lon, time = (_variable(dataset, role, source) for role in ('lat', 'lon', 'time'))
    for axis, name in ((lat, 'lat'), (lon, 'lon')):
        if axis.ndim != 1:
            raise ValueError(f'{source}: {axis.name} has {axis.ndim} dimensions; the totals '
                             f'must be on a regular grid with a 1-D {name} axis')
    horizontal = (lat.dims[0], lon.dims[0])
    time_dims = time.dims
    fields = {role: _horizontal_field(_variable(dataset, role, source), time_dims, horizontal,
                                      source) for role in ('u', 'v')}
    times_s = _posix_seconds(time, source)
    shape = (len(times_s), lat.size, lon.size)
    for role, (values, _) in fields.items():
        if values.shape != shape:
            raise ValueError(f'{source}: {role} has shape {values.shape} after dropping its '
                             f'singleton axes, expected (time, lat, lon) {shape}')
    u, u_in_range = fields['u']
    v, v_in_range = fields['v']
    valid = np.isfinite(u) & np.isfinite(v) & u_in_range & v_in_range
    if max_uncertainty is not None and all(name in dataset.variables
                                           for name in UNCERTAINTY_VARIABLES):
        for name in UNCERTAINTY_VARIABLES:
            error, _ = _horizontal_field(dataset[name], time_dims, horizontal, source,
                                         speed=False)
            valid &= ~np.isnan(error) & ~(error > max_uncertainty)
    if gdop_max is not None and all(name in dataset.variables for name in GDOP_VARIABLES):
        dop_x, dop_y = (_horizontal_field(dataset[name], time_dims, horizontal, source,
                                          speed=False)[0] for name in GDOP_VARIABLES)
        gdop = np.hypot(dop_x, dop_y)
        valid &= ~np.isnan(gdop) & ~(gdop > gdop_max)
    u = np.where(valid, u, np.nan)
    v = np.where(valid, v, np.nan)
    name = Path(source).name
    return Totals(times_s=times_s, lat_deg=np.asarray(lat.values, dtype=float),
                  lon_deg=(np.asarray(lon.values, dtype=float) + 180.0) % 360.0 - 180.0,
                  u_mps=u, v_mps=v, valid=valid, origins=(name,) * len(times_s))


def _horizontal_field(variable: Any, time_dims: tuple[str, ...], horizontal: tuple[str, str],
                      source: str, *, speed: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """A (time, lat, lon) float64 array of variable, with its singleton axes other than these
    dropped (RU COOL's depth z), and the mask of the values within its valid bounds; speed:
    taken to m/s from its units."""
    extra = [dim for dim in variable.dims if dim not in (*time_dims, *horizontal)]
    for dim in extra:
        if variable.sizes[dim] != 1:
            raise ValueError(f'{source}: {variable.name} has an axis {dim} of '
                             f'{variable.sizes[dim]} values; only singleton axes besides '
                             'time, lat and lon (such as a one-level depth) can be dropped')
    squeezed = variable.squeeze(extra) if extra else variable
    if not time_dims:
        squeezed = squeezed.expand_dims('time')
        time_dims = ('time',)
    missing = [dim for dim in (*time_dims, *horizontal) if dim not in squeezed.dims]
    if missing:
        raise ValueError(f'{source}: {variable.name} has no {missing[0]} axis (its axes: '
                         f'{", ".join(variable.dims)})')
    values = np.asarray(squeezed.transpose(*time_dims, *horizontal).values, dtype=float)
    in_range = _within_valid_bounds(values, variable)
    if speed:
        values = values * _speed_factor(variable, source)
    return values, in_range


def _within_valid_bounds(values: np.ndarray, variable: Any) -> np.ndarray:
    """Where values lie within the variable's valid_min/valid_max (or valid_range), which CF
    gives in the packed units: they are unpacked with scale_factor and add_offset first."""
    attrs, encoding = variable.attrs, variable.encoding
    low, high = attrs.get('valid_min'), attrs.get('valid_max')
    if 'valid_range' in attrs:
        low, high = np.asarray(attrs['valid_range'], dtype=float)[:2]
    scale = float(encoding.get('scale_factor', 1.0))
    offset = float(encoding.get('add_offset', 0.0))
    in_range = np.ones(values.shape, dtype=bool)
    with np.errstate(invalid='ignore'):
        if low is not None:
            in_range &= ~(values < float(low) * scale + offset)
        if high is not None:
            in_range &= ~(values > float(high) * scale + offset)
    return in_range


def _speed_factor(variable: Any, source: str) -> float:
    """The factor that takes a velocity variable to m/s, from its units attribute."""
    units = variable.attrs.get('units')
    if units is None:
        raise ValueError(f'{source}: {variable.name} has no units attribute; give it one of '
                         f'{sorted(set(SPEED_UNITS))}')
    factor = SPEED_UNITS.get(' '.join(str(units).split()))
    if factor is None:
        raise ValueError(f'{source}: {variable.name} is in {units!r}; expected one of '
                         f'{sorted(set(SPEED_UNITS))}')
    return factor


def _posix_seconds(time: Any, source: str) -> np.ndarray:
    """The times of a decoded CF time variable as POSIX seconds (UTC)."""
    values = np.atleast_1d(np.asarray(time.values))
    if np.issubdtype(values.dtype, np.datetime64):
        nanoseconds = values.astype('datetime64[ns]').astype(np.int64)
        return nanoseconds.astype(float) / 1e9
    calendar = time.encoding.get('calendar', time.attrs.get('calendar'))
    if values.dtype == object and calendar not in REAL_CALENDARS:
        raise ValueError(f'{source}: {time.name} is in the {calendar!r} calendar; only dates of '
                         f'the real-world calendar ({", ".join(REAL_CALENDARS)}) map to UTC')
    units = time.attrs.get('units', time.encoding.get('units'))
    raise ValueError(f'{source}: {time.name} has units {units!r}, not a CF time of the form '
                     "'UNITS since EPOCH' (e.g. 'hours since 2018-03-01 00:00:00')")


def merge_totals(parts: Sequence[Totals]) -> Totals:
    """One time series from several files, ordered by their time values (not their names).

    Rules: every file must be on the first one's grid (refused otherwise, naming both); a
    time held by two files is kept once if both hold the same data and refused if they differ,
    so overlapping files merge time by time.

    Raises:
        ValueError: naming the files and the time or the grids.
    """
    first = parts[0]
    for part in parts[1:]:
        same = (part.lat_deg.shape == first.lat_deg.shape
                and part.lon_deg.shape == first.lon_deg.shape
                and np.allclose(part.lat_deg, first.lat_deg, rtol=0.0, atol=GRID_TOLERANCE_DEG)
                and np.allclose(part.lon_deg, first.lon_deg, rtol=0.0, atol=GRID_TOLERANCE_DEG))
        if not same:
            raise ValueError(
                f'{part.origins[0]} and {first.origins[0]} are on different grids '
                f'({_grid_text(part)} against {_grid_text(first)}); a set of totals must share '
                'one grid')
    times = np.concatenate([part.times_s for part in parts])
    u = np.concatenate([part.u_mps for part in parts])
    v = np.concatenate([part.v_mps for part in parts])
    valid = np.concatenate([part.valid for part in parts])
    origins = [origin for part in parts for origin in part.origins]
    order = np.argsort(times, kind='stable')
    keep = [int(order[0])]
    for index in order[1:].tolist():
        previous = keep[-1]
        if times[index] != times[previous]:
            keep.append(index)
            continue
        if not (np.array_equal(u[index], u[previous], equal_nan=True)
                and np.array_equal(v[index], v[previous], equal_nan=True)):
            raise ValueError(
                f'{origins[index]} and {origins[previous]} both hold {_utc_text(times[index])} '
                'with different data; a time may be given twice only with the same data')
    return Totals(times_s=times[keep], lat_deg=first.lat_deg, lon_deg=first.lon_deg,
                  u_mps=u[keep], v_mps=v[keep], valid=valid[keep],
                  origins=tuple(origins[index] for index in keep))


def _grid_text(totals: Totals) -> str:
    """'lat a..b x lon c..d (ny x nx)' of a grid."""
    return (f'lat {totals.lat_deg.min():.4f}..{totals.lat_deg.max():.4f} x lon '
            f'{totals.lon_deg.min():.4f}..{totals.lon_deg.max():.4f} '
            f'({len(totals.lat_deg)} x {len(totals.lon_deg)})')


def _utc_text(posix_s: float) -> str:
    """A POSIX time as ISO 8601 UTC."""
    return datetime.fromtimestamp(posix_s, tz=timezone.utc).strftime('%Y-%m-%dT%H:%M:%SZ')


def load_hfradar(path: Any, *, frame: GeoFrame, roi: Roi, gdop_max: float | None = None,
                 max_uncertainty: float | None = DEFAULTS.max_uncertainty,
                 start_time: datetime | None = None, max_fill_m: float = DEFAULTS.max_fill_m,
                 min_known_fraction: float = DEFAULTS.min_known_fraction,
                 mission_s: tuple[float, float] | None = None,
                 max_time_gap_s: float = DEFAULTS.max_time_gap_s,
                 base_dir: Path | None = None) -> GriddedOcean:
    """The HF-radar current over W from the totals path names (resolve_sources, read_totals,
    merge_totals), as the ground truth the AUVs feel and eq. 20 learns.

    Longitudes in 0..360 are taken as -180..180. Masked cells are filled from the nearest
    valid cell of the same time if one lies within max_fill_m, else the current there is
    unknown and taken as zero (the share said in describe()); a time with less than
    min_known_fraction of W known is dropped. Time 0 is start_time (UTC), or the first time of
    the set; with mission_s = (t_0, t_f), some time kept must lie within max_time_gap_s of t_0,
    and the times kept must leave no stretch of the mission longer than that.

    Raises:
        ValueError: naming the file and what is wrong.
    """
    sources = resolve_sources(path, base_dir)
    totals = merge_totals([read_totals(source, gdop_max=gdop_max,
                                       max_uncertainty=max_uncertainty) for source in sources])
    label = sources[0] if len(sources) == 1 else f'{sources[0]} .. ({len(sources)} files)'
    return grid_over_roi(totals, frame=frame, roi=roi, label=label, start_time=start_time,
                         max_fill_m=max_fill_m, min_known_fraction=min_known_fraction,
                         mission_s=mission_s, max_time_gap_s=max_time_gap_s,
                         settings_text=f'gdop_max {gdop_max}, max_uncertainty {max_uncertainty}')


def grid_over_roi(totals: Totals, *, frame: GeoFrame, roi: Roi, label: str,
                  start_time: datetime | None, max_fill_m: float, min_known_fraction: float,
                  mission_s: tuple[float, float] | None, max_time_gap_s: float,
                  settings_text: str) -> GriddedOcean:
    """The GriddedOcean of totals in W's local frame, gaps filled (load_hfradar)."""
    from scipy.ndimage import distance_transform_edt
    lat_order, lon_order = np.argsort(totals.lat_deg), np.argsort(totals.lon_deg)
    x_m, _ = frame.to_local_m(totals.lon_deg[lon_order],
                              np.full(len(lon_order), frame.lat_south_deg))
    _, y_m = frame.to_local_m(np.full(len(lat_order), frame.lon_west_deg),
                              totals.lat_deg[lat_order])
    _check_covers(x_m, y_m, roi, frame, label)
    origin = (_utc(start_time).timestamp() if start_time is not None
              else float(totals.times_s[0]))
    inside = np.ix_((y_m >= 0.0) & (y_m <= roi.length_y_m), (x_m >= 0.0) & (x_m <= roi.length_x_m))
    cell_m = (float(np.median(np.diff(y_m))), float(np.median(np.diff(x_m))))
    kept, u_layers, v_layers, masks, shares = [], [], [], [], []
    best_known = best_valid = 0.0
    for index in range(len(totals.times_s)):
        mask = totals.valid[index][np.ix_(lat_order, lon_order)]
        best_valid = max(best_valid, float(mask[inside].mean()))
        if not mask.any():
            continue
        distance_m, (rows, cols) = distance_transform_edt(~mask, sampling=cell_m,
                                                          return_indices=True)
        unknown = distance_m > max_fill_m
        known = 1.0 - float(unknown[inside].mean())
        best_known = max(best_known, known)
        if known < min_known_fraction:
            continue
        kept.append(index)
        masks.append(mask)
        shares.append((float(mask[inside].mean()), 1.0 - known))
        for field, layers in ((totals.u_mps, u_layers), (totals.v_mps, v_layers)):
            layer = field[index][np.ix_(lat_order, lon_order)][rows, cols]
            layer[unknown] = 0.0
            layers.append(layer)
    if not kept:
        raise ValueError(f'{label}: no time has {100.0 * min_known_fraction:.0f} % of W within '
                         f'{max_fill_m:g} m of a valid cell ({settings_text}; at best '
                         f'{100.0 * best_known:.0f} % of W is, and {100.0 * best_valid:.0f} % of '
                         'the cells over W are valid)')
    t_s = totals.times_s[kept] - origin
    if mission_s is not None:
        _check_time_coverage(t_s, mission_s, max_time_gap_s, label)
    valid_share = float(np.mean([valid for valid, _ in shares]))
    unknown_share = float(np.mean([unknown for _, unknown in shares]))
    files = totals.files
    summary = {
        'source': 'hfradar', 'files': files, 'times_kept': len(kept),
        'times_read': len(totals.times_s), 'first_utc': _utc_text(totals.times_s[kept[0]]),
        'last_utc': _utc_text(totals.times_s[kept[-1]]), 'valid_share_over_w': valid_share,
        'filled_share_over_w': 1.0 - valid_share - unknown_share,
        'unknown_share_over_w': unknown_share}
    return GriddedOcean(
        x_m=x_m, y_m=y_m, t_s=t_s, u_mps=np.array(u_layers), v_mps=np.array(v_layers),
        valid=np.array(masks), summary=summary,
        source=f'HF radar {files[0]}' + (f' .. {files[-1]} ({len(files)} files)'
                                         if len(files) > 1 else '')
        + f', {settings_text}, {100.0 * valid_share:.0f} % valid cells over W, '
        f'{100.0 * summary["filled_share_over_w"]:.0f} % filled, '
        f'{len(kept)} of {len(totals.times_s)} times, up to '
        f'{100.0 * max(unknown for _, unknown in shares):.0f} % of W farther than '
        f'{max_fill_m:g} m from data (current zero there)')


def _check_time_coverage(t_s: np.ndarray, mission_s: tuple[float, float], max_gap_s: float,
                         name: str) -> None:
    """Refuse times none of which lies within max_gap_s of t_0, or that leave a stretch of the
    mission [t_0, t_f] longer than max_gap_s."""
    start_s, end_s = mission_s
    nearest = float(np.min(np.abs(t_s - start_s)))
    if nearest > max_gap_s:
        side = 'begin' if t_s[0] > start_s else 'end'
        edge = t_s[0] if side == 'begin' else t_s[-1]
        raise ValueError(f'{name}: no time covers t_0 = {start_s:g} s: the data kept {side} at '
                         f'{edge:g} s of mission time, {nearest:g} s away (more than '
                         f'current.hfradar.max_time_gap_s, {max_gap_s:g}); set time.start_utc '
                         'to a time the data hold')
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


def _utc(moment: datetime) -> datetime:
    """A datetime with UTC assumed when it is naive."""
    return moment if moment.tzinfo is not None else moment.replace(tzinfo=timezone.utc)
