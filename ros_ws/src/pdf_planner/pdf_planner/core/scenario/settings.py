"""The scenario's settings as one typed, frozen tree: a class per section, and each field's type,
unit, default, bounds and meaning in exactly one place (its `setting(...)`).

`build_settings` parses a scenario mapping into the tree, refusing unknown keys with the
nearest known name and bad values naming the dotted field; every consumer reads the tree,
never the raw YAML. Frozen dataclasses rather than a validation library (pydantic): the tree
is a few dozen plain fields, the standard library keeps a ROS install free of a compiled
dependency, and the refusals keep this project's form (`planner.far_field_pull: must be > 0,
got -1`) from a short validator over the type hints. docs/scenario.md is generated from the
tree (`reference_markdown`; `python -m pdf_planner.core.scenario` prints it).
"""
from __future__ import annotations

import dataclasses
import difflib
import math
import re
import types
import typing
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Any, Callable, Iterable, Mapping

import numpy as np


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names the offending field."""


NAME_PATTERN = re.compile(r'[A-Za-z0-9_-][A-Za-z0-9_.-]{0,99}')
"""A scenario's name: a plain file name, since it names the run's directory under runs/."""

REQUIRED: Any = dataclasses.MISSING
"""The default of a field a scenario must give."""


def suggestion(key: str, known: Iterable[str]) -> str:
    """'; did you mean X?' for the known name closest to key ('' if none is close)."""
    close = difflib.get_close_matches(key, [str(name) for name in known], n=1, cutoff=0.6)
    return f'; did you mean {close[0]!r}?' if close else ''


def as_float(value: Any, field_name: str, *, minimum: float | None = None,
             maximum: float | None = None, strictly_positive: bool = False) -> float:
    """A YAML scalar as a finite float within bounds, or ScenarioError."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f'{field_name}: expected a number, got {value!r}')
    number = float(value)
    if not math.isfinite(number):
        raise ScenarioError(f'{field_name}: must be finite, got {value!r}')
    if strictly_positive and number <= 0.0:
        raise ScenarioError(f'{field_name}: must be > 0, got {number:g}')
    if minimum is not None and number < minimum:
        raise ScenarioError(f'{field_name}: must be >= {minimum:g}, got {number:g}')
    if maximum is not None and number > maximum:
        raise ScenarioError(f'{field_name}: must be <= {maximum:g}, got {number:g}')
    return number


def as_int(value: Any, field_name: str, *, minimum: int | None = None,
           maximum: int | None = None) -> int:
    """A YAML scalar as an int within bounds, or ScenarioError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ScenarioError(f'{field_name}: expected an integer, got {value!r}')
    if minimum is not None and value < minimum:
        raise ScenarioError(f'{field_name}: must be >= {minimum}, got {value}')
    if maximum is not None and value > maximum:
        raise ScenarioError(f'{field_name}: must be <= {maximum}, got {value}')
    return int(value)


def as_points(value: Any, field_name: str, *, count: int | None = None) -> np.ndarray:
    """A YAML list of [x, y] pairs as a finite (N, 2) float array, or ScenarioError."""
    try:
        points = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ScenarioError(f'{field_name}: expected a list of [x, y] pairs ({error})') from None
    if points.ndim != 2 or points.shape[1] != 2:
        raise ScenarioError(f'{field_name}: expected a list of [x, y] pairs, got shape '
                            f'{points.shape}')
    if not np.all(np.isfinite(points)):
        raise ScenarioError(f'{field_name}: contains NaN or inf')
    if count is not None and len(points) != count:
        raise ScenarioError(f'{field_name}: expected {count} points, got {len(points)}')
    return points


def parse_utc(value: Any, field_name: str) -> datetime | None:
    """An ISO 8601 date and time (YAML may give it parsed) as an aware UTC datetime, a naive
    one taken as UTC; None stays None."""
    if value is None:
        return None
    if isinstance(value, datetime):
        moment = value
    else:
        try:
            moment = datetime.fromisoformat(str(value))
        except ValueError:
            raise ScenarioError(f'{field_name}: expected an ISO 8601 UTC time such as '
                                f'2012-06-01T00:00:00Z, got {value!r}') from None
    if moment.tzinfo is None:
        return moment.replace(tzinfo=timezone.utc)
    return moment.astimezone(timezone.utc)


def setting(default: Any = REQUIRED, *, doc: str, unit: str = '',
            minimum: float | None = None, maximum: float | None = None,
            above: float | None = None, below: float | None = None,
            choices: tuple[Any, ...] | None = None,
            parse: Callable[[Any, str], Any] | None = None, shown: str | None = None) -> Any:
    """A field of a settings section.

    Args:
        default: its value when a scenario leaves it out (REQUIRED: a scenario must give it).
        doc: one line: what it means (and the paper's symbol).
        unit: its unit ('m', 'm/s', 's', ...), '' for none.
        minimum, maximum: bounds, inclusive; above, below: exclusive bounds.
        choices: the values it may take.
        parse: converts the YAML value (value, dotted name) where the type alone does not say
            how (points, polygons, dates); it raises ScenarioError.
        shown: how the reference shows the default, where repr does not serve.
    """
    spec = {'doc': doc, 'unit': unit, 'minimum': minimum, 'maximum': maximum, 'above': above,
            'below': below, 'choices': choices, 'parse': parse, 'shown': shown}
    if isinstance(default, type) and dataclasses.is_dataclass(default):
        return field(default_factory=default, metadata=spec)
    return field(default=default, metadata=spec)


def _points(value: Any, name: str) -> tuple[tuple[float, float], ...]:
    return tuple(tuple(point) for point in as_points(value, name).tolist())


def _optional_points(value: Any, name: str) -> tuple[tuple[float, float], ...] | None:
    return None if value is None else _points(value, name)


def _polygons(value: Any, name: str) -> tuple[tuple[tuple[float, float], ...], ...]:
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(f'{name}: expected a list of polygons, got {value!r}')
    return tuple(_points(polygon, f'{name}[{index}]') for index, polygon in enumerate(value))


def _pair(value: Any, name: str) -> tuple[float, float]:
    points = as_points([value], name)
    return float(points[0, 0]), float(points[0, 1])


def _optional_pair(value: Any, name: str) -> tuple[float, float] | None:
    return None if value is None else _pair(value, name)


def _matrix(value: Any, name: str) -> tuple[tuple[float, float], tuple[float, float]]:
    rows = as_points(value, name, count=2)
    return (float(rows[0, 0]), float(rows[0, 1])), (float(rows[1, 0]), float(rows[1, 1]))


def _cells(value: Any, name: str) -> tuple[int, int]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ScenarioError(f'{name}: expected [nx, ny], got {value!r}')
    return (as_int(value[0], f'{name}[0]', minimum=2), as_int(value[1], f'{name}[1]', minimum=2))


def _heading_distribution(value: Any, name: str) -> str | tuple[float, ...]:
    if value == 'uniform':
        return 'uniform'
    if not isinstance(value, (list, tuple)):
        raise ScenarioError(f"{name}: expected 'uniform' or a list of weights, got {value!r}")
    return tuple(as_float(weight, f'{name}[{index}]', minimum=0.0)
                 for index, weight in enumerate(value))


def _weights(value: Any, name: str) -> tuple[Any, ...] | None:
    if value is None:
        return None
    try:
        weights = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ScenarioError(f'{name}: expected numbers, got {value!r}') from None
    if weights.ndim not in (1, 2):
        raise ScenarioError(f'{name}: expected one row of weights, or one per collocation '
                            f'time, got shape {weights.shape}')
    if not np.all(np.isfinite(weights)):
        raise ScenarioError(f'{name}: contains NaN or inf')
    return tuple(tuple(row) if isinstance(row, list) else row for row in weights.tolist())


def _data_path(value: Any, name: str) -> str | tuple[str, ...]:
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)) and value and all(
            isinstance(item, str) and item for item in value):
        return tuple(value)
    raise ScenarioError(f'{name}: expected a file, directory, glob or URL, or a list of them, '
                        f'got {value!r}')


def _name(value: Any, name: str) -> str:
    if not isinstance(value, str) or not NAME_PATTERN.fullmatch(value):
        raise ScenarioError(f'{name}: {value!r} is not a plain name (up to 100 letters, digits, '
                            "'_', '-' and '.', not starting with '.'): it names the run's "
                            'directory under runs/')
    return value


class Section:
    """A settings section: a frozen dataclass whose fields are `setting`s; constructing one
    checks each value against its bounds and choices."""

    def __post_init__(self) -> None:
        for item in dataclasses.fields(self):  # type: ignore[arg-type]
            _check_bounds(getattr(self, item.name), item.name, item.metadata)


def _check_bounds(value: Any, name: str, spec: Mapping[str, Any]) -> None:
    """Refuse a value outside a field's bounds or choices (None passes: optional)."""
    if value is None or not spec:
        return
    if spec['choices'] is not None and value not in spec['choices']:
        raise ScenarioError(f'{name}: expected one of {spec["choices"]}, got {value!r}')
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return
    if not math.isfinite(value):
        raise ScenarioError(f'{name}: must be finite, got {value!r}')
    if spec['above'] is not None and not value > spec['above']:
        raise ScenarioError(f'{name}: must be > {spec["above"]:g}, got {value:g}')
    if spec['below'] is not None and not value < spec['below']:
        raise ScenarioError(f'{name}: must be < {spec["below"]:g}, got {value:g}')
    if spec['minimum'] is not None and value < spec['minimum']:
        raise ScenarioError(f'{name}: must be >= {spec["minimum"]:g}, got {value:g}')
    if spec['maximum'] is not None and value > spec['maximum']:
        raise ScenarioError(f'{name}: must be <= {spec["maximum"]:g}, got {value:g}')


def choices_of(cls: type, name: str) -> tuple[Any, ...]:
    """The values field name of section cls may take."""
    return next(item.metadata['choices'] for item in dataclasses.fields(cls) if item.name == name)


def section(cls: type) -> type:
    """Decorator: cls as a frozen, keyword-only settings section."""
    return dataclass(frozen=True, kw_only=True)(cls)


# --- the sections ----------------------------------------------------------------------------

@section
class RoiSettings(Section):
    """The rectangular region of interest W = [0, L1] x [0, L2] and where it lies on the Earth."""

    length_x_m: float = setting(REQUIRED, doc='L1, W\'s extent east', unit='m', above=0.0)
    length_y_m: float = setting(REQUIRED, doc='L2, W\'s extent north', unit='m', above=0.0)
    lon_west_deg: float = setting(-74.1, doc='longitude of W\'s south-west corner', unit='deg',
                                  minimum=-180.0, maximum=180.0)
    lat_south_deg: float = setting(38.6, doc='latitude of W\'s south-west corner', unit='deg',
                                   minimum=-89.0, maximum=89.0)
    lon_east_deg: float | None = setting(None, doc='east bound; must agree with the corner and '
                                         'L1 (checked), null: implied', unit='deg')
    lat_north_deg: float | None = setting(None, doc='north bound; must agree with the corner '
                                          'and L2 (checked), null: implied', unit='deg')


@section
class TimeSettings(Section):
    """Mission time [t_0, t_f] in steps of t_s."""

    start_s: float = setting(0.0, doc='t_0', unit='s')
    end_s: float = setting(REQUIRED, doc='t_f (after t_0)', unit='s')
    step_s: float = setting(1.0, doc='t_s, the simulation step', unit='s', above=0.0)
    start_utc: datetime | None = setting(None, doc='the UTC date and time of t_0 (ISO 8601): an '
                                         'HF-radar set\'s time origin; null: the data\'s first '
                                         'time', parse=parse_utc)


@section
class FleetSettings(Section):
    """The AUVs: how many, how fast, what they sense, where they start."""

    count: int = setting(12, doc='n, the number of AUVs', minimum=1)
    speed_mps: float = setting(2.0, doc='V, speed over ground, the speed PID\'s reference',
                               unit='m/s', above=0.0)
    fov_radius_m: float = setting(5000.0, doc='r, the FOV radius (eqs. 7, 14)', unit='m',
                                  above=0.0)
    clearance_m: float = setting(1000.0, doc='every start this far from the obstacles '
                                 '(sampled: the walls too)', unit='m', minimum=0.0)
    initial_positions: str = setting('listed', doc='listed (initial_positions_m), grid (any n) '
                                     'or sampled (n draws of f*(x, t_0))',
                                     choices=('listed', 'grid', 'sampled'))
    initial_positions_m: tuple[tuple[float, float], ...] | None = setting(
        None, doc='the n starts [x, y] when listed', unit='m', parse=_optional_points,
        shown='null')
    sampling_draw: int = setting(0, doc='sampled: which draw of n positions (seeded by seed and '
                                 'it); compare several', minimum=0)


@section
class ObstacleSettings(Section):
    """The fixed convex obstacles B_i, sensed online (Sec. II)."""

    sensing_range_m: float = setting(10000.0, doc='an obstacle becomes known when an AUV comes '
                                     'this close', unit='m', above=0.0)
    collision_distance_m: float = setting(100.0, doc='two AUVs closer than this collide',
                                          unit='m', minimum=0.0)
    polygons_m: tuple[tuple[tuple[float, float], ...], ...] = setting(
        (), doc='convex polygons, vertices counter-clockwise', unit='m', parse=_polygons,
        shown='[]')


@section
class TrackDetectionSettings(Section):
    """P_t of eqs. 5-8: the targets' tracks and how the integrals are evaluated."""

    required_detections: int = setting(3, doc='k, detections by distinct sensors that detect a '
                                       'track', minimum=1)
    track_duration_s: float = setting(3600.0, doc='Delta T over which a target keeps speed and '
                                      'heading', unit='s', above=0.0)
    target_speed_min_mps: float = setting(1.0, doc='V_min', unit='m/s', minimum=0.0)
    target_speed_max_mps: float = setting(5.0, doc='V_max (>= V_min)', unit='m/s', minimum=0.0)
    speed_samples: int = setting(4, doc='target speeds sampled in [V_min, V_max]', minimum=1)
    heading_samples: int = setting(36, doc='target headings sampled in [0, 2 pi)', minimum=1)
    heading_distribution: str | tuple[float, ...] = setting(
        'uniform', doc="f_theta: 'uniform', or a weight per heading sample",
        parse=_heading_distribution)
    formula: str = setting('binomial', doc='binomial (exact) or poisson (eq. 8\'s)',
                           choices=('binomial', 'poisson'))
    grid_cells: tuple[int, int] = setting((128, 128), doc='density grid over W for the FFT '
                                          'correlation [nx, ny], each >= 2', parse=_cells)
    start_stride: int = setting(4, doc='target start points every this many cells in x and y',
                                minimum=1)


@section
class KeyFrameSettings(Section):
    """A Gaussian component at one time (linear between key frames)."""

    time_s: float = setting(REQUIRED, doc='time of the key frame', unit='s')
    mean_m: tuple[float, float] | None = setting(
        None, doc='mean [x, y]: required, but left out after the first frame with mixture.drift: '
        'current', unit='m', parse=_optional_pair)
    covariance_m2: tuple[tuple[float, float], tuple[float, float]] = setting(
        REQUIRED, doc='covariance [[xx, xy], [xy, yy]], positive definite', unit='m^2',
        parse=_matrix)


@section
class ComponentSettings(Section):
    """A component f_i of eq. 9, by its key frames."""

    key_frames: tuple[KeyFrameSettings, ...] = setting(REQUIRED, doc='key frames, in '
                                                       'increasing time (at least one)')


@section
class MixtureSettings(Section):
    """The time-varying Gaussian mixture of eq. 9."""

    collocation_count: int = setting(18, doc='M, collocation times t_k = t_0 + k Delta t',
                                     minimum=1)
    drift: str = setting('none', doc='none: components move between their key frames; current: '
                         'each mean drifts with the current from its first key frame (the later '
                         'frames give covariances only)', choices=('none', 'current'))
    drift_step_s: float = setting(600.0, doc='current: the drifting means\' key frames, one RK4 '
                                  'step apart', unit='s', above=0.0)
    components: tuple[ComponentSettings, ...] = setting((), doc='the m components (at least '
                                                        'one)', shown='[]')
    weights: tuple[float, ...] | tuple[tuple[float, ...], ...] | None = setting(
        None, doc='w_ik: one row, or one per t_k; null: equal weights', parse=_weights)


@section
class OptimizerSection(Section):
    """The NLP of eqs. 10-12 over the mixing weights."""

    random_starts: int = setting(4, doc='random starts besides the uniform weights', minimum=0)
    max_weight_change_per_step: float | None = setting(
        None, doc='coupling: max |w_ik - w_i,k-1|; null: none', above=0.0, maximum=1.0)
    joint_coupling: bool = setting(True, doc='with coupling: backward sweep and a joint polish '
                                   'of all w_ik')
    tolerance: float = setting(1e-10, doc='SLSQP ftol on P_t / P_t(uniform weights)', above=0.0)
    max_iterations: int = setting(100, doc='SLSQP (reachability: SLP) iterations per start',
                                  minimum=1)
    enabled: bool = setting(True, doc='false: keep mixture.weights (equal if absent), as Sec. V '
                            'does')
    reachability: bool = setting(False, doc='f*(t_1) reachable from the deployment and f*(t_k+1) '
                                 'from f*(t_k) at fleet.speed_mps (mass transport)')
    objective: str = setting('paper', doc='paper: eq. 10 on f*; mission: P_t of the fleet moving '
                             'from its deployment to f*', choices=('paper', 'mission'))
    replan_period_s: float | None = setting(
        None, doc='reachability or mission: solve again from the fleet state this often (a '
        'multiple of time.step_s); null: never', unit='s', above=0.0)


@section
class ShelfFlowParams(Section):
    """The synthetic shelf flow (core.ocean.synthetic): along-shelf mean current, M2 tide,
    drifting eddies."""

    mean_speed_mps: float = setting(0.27, doc='along-shelf current at the ROI centre',
                                    unit='m/s', minimum=0.0)
    mean_heading_deg: float = setting(215.0, doc='direction it flows toward, clockwise from '
                                      'north', unit='deg')
    mean_shear_fraction: float = setting(0.15, doc='the along-shelf speed grows offshore by up '
                                         'to this fraction')
    tide_major_mps: float = setting(0.08, doc='M2 tidal ellipse, semi-major axis', unit='m/s',
                                    minimum=0.0)
    tide_minor_mps: float = setting(0.03, doc='semi-minor axis (> 0: counter-clockwise)',
                                    unit='m/s')
    tide_heading_deg: float = setting(125.0, doc='direction of the major axis, clockwise from '
                                      'north', unit='deg')
    tide_period_s: float = setting(44714.2, doc='M2, 12.42 h', unit='s', above=0.0)
    eddy_count: int = setting(3, doc='drifting eddies', minimum=0)
    eddy_speed_mps: float = setting(0.06, doc='peak swirl speed of the largest eddy',
                                    unit='m/s', minimum=0.0)
    eddy_radius_m: float = setting(18000.0, doc='radius of peak swirl', unit='m', above=0.0)
    eddy_drift_mps: float = setting(0.05, doc='down-shelf drift of the eddies', unit='m/s',
                                    minimum=0.0)


@section
class HfRadarSettings(Section):
    """HF-radar totals as the ground truth (core.ocean.hfradar)."""

    path: str | tuple[str, ...] = setting('', doc='totals as published: a file, directory, glob '
                                          'or list, relative to the scenario, or an OPeNDAP URL',
                                          parse=_data_path, shown="''")
    gdop_max: float | None = setting(1.25, doc='HFRNet: cells with sqrt(DOPx^2 + DOPy^2) above '
                                     'this are masked; null: no mask', above=0.0)
    max_uncertainty: float | None = setting(0.6, doc='RU COOL: cells with u_err or v_err above '
                                            'this are masked (Rutgers\' threshold); null: none',
                                            above=0.0)
    max_fill_m: float = setting(10000.0, doc='nearest-cell fill spreads a value this far; '
                                'beyond, zero current', unit='m', above=0.0)
    min_known_fraction: float = setting(0.5, doc='a time is used only if this share of W is '
                                        'within max_fill_m', minimum=0.0, maximum=1.0)
    max_time_gap_s: float = setting(3600.0, doc='the times used leave no longer stretch of '
                                    '[t_0, t_f] bare, and one lies this close to t_0', unit='s',
                                    above=0.0)


@section
class CurrentSettings(Section):
    """The ocean current: its ground truth and the network of eq. 20 trained on it."""

    source: str = setting('synthetic', doc='ground truth: synthetic or hfradar',
                          choices=('synthetic', 'hfradar'))
    hidden_units: int = setting(20, doc='s, sigmoids in the hidden layer', minimum=1)
    training_grid: tuple[int, int] = setting((25, 25), doc='forecast samples along x and y over '
                                             'W [nx, ny], each >= 2', parse=_cells)
    training_interval_s: float = setting(1800.0, doc='forecast sampled this often over [t_0, '
                                         't_f]', unit='s', above=0.0)
    max_epochs: int = setting(400, doc='trainbr Levenberg-Marquardt epochs', minimum=1)
    init_seed: int = setting(0, doc='seed of the initial weights (Nguyen-Widrow)', minimum=0)
    query_margin_m: float = setting(10000.0, doc='the service refuses points farther outside W',
                                    unit='m', minimum=0.0)
    query_margin_s: float = setting(3600.0, doc='... and times farther outside the training '
                                    'data', unit='s', minimum=0.0)
    synthetic: ShelfFlowParams = setting(ShelfFlowParams, doc='the synthetic ground truth')
    hfradar: HfRadarSettings = setting(HfRadarSettings, doc='the HF-radar ground truth')


@section
class GoalSettings(Section):
    """The goals attraction (core.planning.goals): a goal picked from f* per AUV."""

    cell_m: float = setting(1000.0, doc='grid on which the maxima of f* are searched', unit='m',
                            above=0.0)
    exclusion_m: float = setting(5000.0, doc='each goal cuts a disk of this radius out of f* '
                                 '(eq. 14)', unit='m', above=0.0)
    clearance_m: float = setting(5000.0, doc='goals keep this far from known obstacles and the '
                                 'walls', unit='m', minimum=0.0)
    arrival_m: float = setting(1000.0, doc='the pull to the goal falls off linearly inside this',
                               unit='m', above=0.0)


@section
class EscapeParams(Section):
    """Local minima (core.planning.local_minima): the stuck detector and the escape."""

    window_steps: int = setting(600, doc='sliding window of the stuck detector', unit='steps',
                                minimum=1)
    progress_ratio: float = setting(0.25, doc='net displacement / path length below this: no '
                                    'progress', above=0.0)
    opposition_ratio: float = setting(0.25, doc='obstacle force opposing the PDF pull, relative '
                                      'to it', above=0.0)
    station_tolerance: float = setting(0.5, doc='|grad log f*| r below this: on station at a '
                                       'mode, not stuck', above=0.0)
    fill_cell_m: float = setting(1000.0, doc='grid of the best-first filling of the trap\'s '
                                 'basin', unit='m', above=0.0)
    fill_radius_m: float = setting(30000.0, doc='half-width of that grid', unit='m', above=0.0)
    escape_gain: float = setting(2.0, doc='pull along the filling path, relative to the trap\'s '
                                 'PDF pull', above=0.0)
    kick_steps: int = setting(120, doc='random-walk kick when no exit is found or grad U '
                              'vanishes', unit='steps', minimum=1)


@section
class LoiterParams(Section):
    """Station keeping at constant speed (core.planning.loiter): a circle round a station point
    that follows eq. 21's equilibrium."""

    enabled: bool = setting(True, doc='false: eq. 22 on station too (the AUV circles the '
                            'equilibrium as tightly as it can turn)')
    radius_m: float = setting(500.0, doc='R of the circle around the station point', unit='m',
                              above=0.0)
    centre_speed_mps: float = setting(0.25, doc='the station point follows eq. 21\'s '
                                      'equilibrium this fast', unit='m/s', above=0.0)
    exit_distance_m: float = setting(2000.0, doc='farther than this from the station point: '
                                     'eq. 22 again (more than radius_m)', unit='m', above=0.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.exit_distance_m <= self.radius_m:
            raise ScenarioError(f'exit_distance_m: must exceed radius_m ({self.radius_m:g}), '
                                f'got {self.exit_distance_m:g}')


@section
class PlannerSettings(Section):
    """The potential of eq. 21 and its planner, or a baseline."""

    mode: str = setting('pdf', doc='pdf (eqs. 13-22), or a baseline: static (station keeping) '
                        'or lloyd (density-weighted Voronoi)', choices=('pdf', 'static', 'lloyd'))
    baseline_time_constant_s: float = setting(300.0, doc='baselines: speed = min(V, distance '
                                              'to goal / this)', unit='s', above=0.0)
    lloyd_cell_m: float = setting(1000.0, doc='lloyd: grid of the Voronoi cells and centroids',
                                  unit='m', above=0.0)
    attraction_weight: float = setting(1.0, doc='w_f of eq. 21', minimum=0.0)
    energy_weight: float = setting(1.0, doc='w_E of eq. 21', minimum=0.0)
    repulsion_gain: float = setting(200.0, doc='eta of eqs. 16 and 18 (lengths in km)',
                                    minimum=0.0)
    auv_influence_m: float = setting(10000.0, doc='rho_0 between AUVs (eq. 18)', unit='m',
                                     above=0.0)
    obstacle_influence_m: float = setting(5000.0, doc='rho_0 from obstacles and the ROI '
                                          'boundary (eq. 16)', unit='m', above=0.0)
    auv_radius_m: float = setting(50.0, doc='grows obstacles into C-obstacles (eq. 17)',
                                  unit='m', minimum=0.0)
    attraction: str = setting('goals', doc='paper: eq. 15 alone; log_density: plus a pull along '
                              'grad log pi; goals: plus a pull to a goal picked from f* per AUV',
                              choices=('paper', 'log_density', 'goals'))
    far_field_pull: float = setting(2.0, doc='pull of the far field (log_density, goals)',
                                    unit='U/km', above=0.0)
    goals: GoalSettings = setting(GoalSettings, doc='the goals attraction')
    cutout: str = setting('smooth', doc='eq. 14 cut-out: hard (the paper\'s) or smooth (a ramp '
                          'beyond r)', choices=('hard', 'smooth'))
    cutout_smoothing_m: float = setting(5000.0, doc='smooth: L ramps from 0 at r to 1 at r + '
                                        'this', unit='m', above=0.0)
    current_horizon_s: float = setting(600.0, doc='the current is fetched for this long ahead, '
                                       'on a space-time grid', unit='s', above=0.0)
    current_grid_points: int = setting(5, doc='points per axis of that grid', minimum=2)
    escape: EscapeParams = setting(EscapeParams, doc='local minima')
    max_course_change_deg: float | None = setting(
        90.0, doc='outside escapes the commanded course turns at most this much from one step '
        'to the next; null: eq. 22\'s heading as it comes', unit='deg', above=0.0,
        maximum=180.0)
    loiter: LoiterParams = setting(LoiterParams, doc='station keeping at constant speed')


@section
class VehicleSettings(Section):
    """The 3-DOF AUV of eq. 1 (REMUS-100-like, Prestero 2001) and its autopilot."""

    mass_kg: float = setting(30.5, doc='m (1.33 m long, 0.19 m diameter)', unit='kg', above=0.0)
    added_mass_surge_kg: float = setting(0.93, doc='-X_udot', unit='kg', above=0.0)
    added_mass_sway_kg: float = setting(35.5, doc='-Y_vdot', unit='kg', above=0.0)
    yaw_inertia_kgm2: float = setting(3.45, doc='I_z', unit='kg m^2', above=0.0)
    added_yaw_inertia_kgm2: float = setting(4.88, doc='-N_rdot', unit='kg m^2', above=0.0)
    damping_surge_linear_nspm: float = setting(1.0, doc='X_u', unit='N/(m/s)', minimum=0.0)
    damping_sway_linear_nspm: float = setting(57.0, doc='Y_v (Prestero\'s Y_uv at 2 m/s)',
                                              unit='N/(m/s)', minimum=0.0)
    damping_yaw_linear_nmsprad: float = setting(12.3, doc='N_r (Prestero\'s N_ur at 2 m/s)',
                                                unit='N m/(rad/s)', minimum=0.0)
    damping_surge_quadratic_kgpm: float = setting(1.62, doc='X_u|u|', unit='N/(m/s)^2',
                                                  minimum=0.0)
    damping_sway_quadratic_kgpm: float = setting(130.0, doc='Y_v|v| (cross-flow drag)',
                                                 unit='N/(m/s)^2', minimum=0.0)
    damping_yaw_quadratic_kgm2: float = setting(9.5, doc='N_r|r| (cross-flow drag)',
                                                unit='N m/(rad/s)^2', minimum=0.0)
    thrust_max_n: float = setting(17.6, doc='full thrust (3.0 m/s through the water)', unit='N',
                                  above=0.0)
    thrust_reverse_max_n: float = setting(5.0, doc='astern thrust limit', unit='N', above=0.0)
    rudder_max_deg: float = setting(15.0, doc='rudder deflection limit', unit='deg', above=0.0,
                                    below=90.0)
    rudder_lift_coefficient_kgprad: float = setting(9.64, doc='Y_uu delta',
                                                    unit='N/((m/s)^2 rad)', above=0.0)
    rudder_lever_arm_m: float = setting(0.64, doc='fins aft of the centre of gravity', unit='m',
                                        above=0.0)
    speed_kp_nspm: float = setting(15.0, doc='speed-over-ground PID, proportional',
                                   unit='N/(m/s)', minimum=0.0)
    speed_ki_npm: float = setting(2.0, doc='integral', unit='N/m', minimum=0.0)
    speed_kd_ns2pm: float = setting(2.0, doc='derivative', unit='N/(m/s^2)', minimum=0.0)
    course_kp: float = setting(0.5, doc='course-over-ground PID, proportional',
                               unit='rad/rad', minimum=0.0)
    course_ki_ps: float = setting(0.005, doc='integral', unit='1/s', minimum=0.0)
    course_kd_s: float = setting(0.25, doc='derivative, on the yaw rate', unit='s', minimum=0.0)
    course_blend_speed_mps: float = setting(1.0, doc='below this surge the course is blended to '
                                            'the heading', unit='m/s', above=0.0)
    max_substep_s: float = setting(0.5, doc='internal sub-step of the autopilot', unit='s',
                                   above=0.0)
    max_turn_rate_deg_s: float | None = setting(
        5.0, doc='the autopilot\'s yaw-rate limit (the rudder bounded to hold it): r_max of the '
        'REMUS 100 heading autopilot in Fossen\'s Python Vehicle Simulator (remus100.py, after '
        'his Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed., 2021); null: '
        'the rudder limit alone', unit='deg/s', above=0.0)


@section
class ScenarioSettings(Section):
    """A whole scenario."""

    name: str = setting(REQUIRED, doc='a plain name: it names the run\'s directory', parse=_name)
    seed: int = setting(REQUIRED, doc='seed of every random draw of the mission', minimum=0)
    roi: RoiSettings = setting(REQUIRED, doc='W')
    time: TimeSettings = setting(REQUIRED, doc='mission time')
    fleet: FleetSettings = setting(FleetSettings, doc='the AUVs')
    obstacles: ObstacleSettings = setting(ObstacleSettings, doc='the obstacles')
    track_detection: TrackDetectionSettings = setting(TrackDetectionSettings, doc='P_t')
    mixture: MixtureSettings = setting(MixtureSettings, doc='eq. 9')
    optimizer: OptimizerSection = setting(OptimizerSection, doc='eqs. 10-12')
    current: CurrentSettings = setting(CurrentSettings, doc='eq. 20 and its ground truth')
    planner: PlannerSettings = setting(PlannerSettings, doc='eq. 21')
    vehicle: VehicleSettings = setting(VehicleSettings, doc='eq. 1')


# --- building the tree -----------------------------------------------------------------------

def build_settings(raw: Any) -> ScenarioSettings:
    """The validated, frozen tree of a scenario mapping (as parsed from YAML).

    Raises:
        ScenarioError: naming the first offending field: unknown (with the nearest known
            name), missing, or of a bad type or value.
    """
    if not isinstance(raw, Mapping):
        raise ScenarioError(f'scenario: expected a mapping at the top level, got '
                            f'{type(raw).__name__}')
    problems = unknown_fields(ScenarioSettings, raw, '')
    if problems:
        raise ScenarioError('; '.join(problems[:5]) + (
            f' (and {len(problems) - 5} more)' if len(problems) > 5 else ''))
    settings = build_section(ScenarioSettings, raw, '')
    time = settings.time
    if time.end_s <= time.start_s:
        raise ScenarioError(f'time.end_s: must be > time.start_s ({time.start_s:g}), got '
                            f'{time.end_s:g}')
    detection = settings.track_detection
    if detection.target_speed_max_mps < detection.target_speed_min_mps:
        raise ScenarioError(f'track_detection.target_speed_max_mps: must be >= '
                            f'target_speed_min_mps ({detection.target_speed_min_mps:g}), got '
                            f'{detection.target_speed_max_mps:g}')
    return settings


def unknown_fields(cls: type, raw: Any, where: str) -> list[str]:
    """Every key of raw, through its sections and lists of sections, that names no field of the
    tree, as 'dotted.name: unknown field; did you mean ...?'."""
    if not isinstance(raw, Mapping):
        return []
    hints = typing.get_type_hints(cls)
    known = {item.name for item in dataclasses.fields(cls)}
    problems = []
    for key, value in raw.items():
        dotted = _dotted(where, str(key))
        if key not in known:
            problems.append(f'{dotted}: unknown field{suggestion(str(key), known)}')
            continue
        hint = hints[key]
        arguments = typing.get_args(hint)
        if dataclasses.is_dataclass(hint):
            problems += unknown_fields(hint, value, dotted)
        elif (typing.get_origin(hint) is tuple and len(arguments) == 2
              and dataclasses.is_dataclass(arguments[0]) and isinstance(value, list)):
            for index, item in enumerate(value):
                problems += unknown_fields(arguments[0], item, f'{dotted}[{index}]')
    return problems


def build_section(cls: type, raw: Any, where: str) -> Any:
    """One section of the tree from its mapping (None: every default)."""
    label = where or 'scenario'
    if raw is None:
        raw = {}
    if not isinstance(raw, Mapping):
        raise ScenarioError(f'{label}: expected a mapping, got {type(raw).__name__}')
    known = {item.name: item for item in dataclasses.fields(cls)}
    unknown = [key for key in raw if key not in known]
    if unknown:
        problems = [f'{_dotted(where, key)}: unknown field{suggestion(str(key), known)}'
                    for key in unknown]
        raise ScenarioError('; '.join(problems[:5]) + (
            f' (and {len(problems) - 5} more)' if len(problems) > 5 else ''))
    hints = typing.get_type_hints(cls)
    values: dict[str, Any] = {}
    for name, item in known.items():
        dotted = _dotted(where, name)
        if name not in raw:
            if item.default is dataclasses.MISSING and \
                    item.default_factory is dataclasses.MISSING:
                raise ScenarioError(f'{dotted}: missing')
            continue
        values[name] = _convert(raw[name], hints[name], dotted, item.metadata)
    try:
        return cls(**values)
    except ScenarioError as error:
        raise ScenarioError(f'{_dotted(where, str(error))}') from None


def _dotted(where: str, name: str) -> str:
    return f'{where}.{name}' if where else name


def _convert(value: Any, hint: Any, name: str, spec: Mapping[str, Any]) -> Any:
    """A YAML value as the field's type (bounds are checked by the section)."""
    if spec.get('parse') is not None:
        return spec['parse'](value, name)
    options = typing.get_args(hint) if isinstance(hint, types.UnionType) else ()
    if options and type(None) in options:
        if value is None:
            return None
        (hint,) = [option for option in options if option is not type(None)]
    if dataclasses.is_dataclass(hint):
        return build_section(hint, value, name)
    origin, arguments = typing.get_origin(hint), typing.get_args(hint)
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ScenarioError(f'{name}: expected a list, got {value!r}')
        if len(arguments) == 2 and arguments[1] is Ellipsis:
            return tuple(_convert(item, arguments[0], f'{name}[{index}]', {})
                         for index, item in enumerate(value))
        if len(value) != len(arguments):
            raise ScenarioError(f'{name}: expected {len(arguments)} values, got {value!r}')
        return tuple(_convert(item, argument, f'{name}[{index}]', {})
                     for index, (item, argument) in enumerate(zip(value, arguments)))
    if hint is float:
        return as_float(value, name)
    if hint is int:
        return as_int(value, name)
    if hint is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f'{name}: expected true or false, got {value!r}')
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ScenarioError(f'{name}: expected a string, got {value!r}')
        return value
    raise TypeError(f'{name}: no conversion for {hint!r}')


def field_paths(cls: type = ScenarioSettings, where: str = '') -> list[str]:
    """Every dotted field name of the tree (sections included), e.g. 'planner.goals.cell_m'."""
    paths = []
    hints = typing.get_type_hints(cls)
    for item in dataclasses.fields(cls):
        dotted = _dotted(where, item.name)
        paths.append(dotted)
        if dataclasses.is_dataclass(hints[item.name]):
            paths += field_paths(hints[item.name], dotted)
    return paths


def reference_markdown() -> str:
    """docs/scenario.md: every section and field of the tree with its type, unit, default,
    bounds and meaning."""
    lines = ['# Scenario reference', '',
             'Every field a scenario may give, generated from the settings tree '
             '(`pdf_planner.core.scenario.settings`; '
             '`python -m pdf_planner.core.scenario > docs/scenario.md` writes this file, '
             'and a test fails when it is stale). A field left out takes its default; '
             '**required** fields have none. '
             '`ros_ws/src/pdf_planner/config/paper_mission.yaml` is the paper\'s scenario, '
             'written out in full.', '']
    lines += _section_markdown(ScenarioSettings, '')
    return '\n'.join(lines) + '\n'


def _section_markdown(cls: type, where: str) -> list[str]:
    hints = typing.get_type_hints(cls)
    title = where or 'top level'
    lines = [f'## `{title}`' if where else f'## {title}', '', (cls.__doc__ or '').strip(), '',
             '| field | type | unit | default | bounds | meaning |', '|---|---|---|---|---|---|']
    nested = []
    for item in dataclasses.fields(cls):
        hint = hints[item.name]
        doc = item.metadata['doc'].replace('|', '\\|')
        if dataclasses.is_dataclass(hint):
            nested.append((hint, _dotted(where, item.name)))
            lines.append(f'| `{item.name}` | section | | | | {doc} (below) |')
            continue
        arguments = typing.get_args(hint)
        if typing.get_origin(hint) is tuple and arguments and \
                dataclasses.is_dataclass(arguments[0]):
            nested.append((arguments[0], f'{_dotted(where, item.name)}[i]'))
            doc += ' (below)'
        spec = item.metadata
        lines.append(f'| `{item.name}` | {_type_text(hint)} | {spec["unit"]} | '
                     f'{_default_text(item)} | {_bounds_text(spec)} | {doc} |')
    lines.append('')
    for hint, dotted in nested:
        lines += _section_markdown(hint, dotted)
    return lines


def _type_text(hint: Any) -> str:
    text = getattr(hint, '__name__', None) if not typing.get_args(hint) else None
    text = re.sub(r'[A-Za-z_][\w]*\.(?=[A-Za-z_])', '', text or str(hint))
    return text.replace('|', '\\|')


def _default_text(item: dataclasses.Field) -> str:
    if item.default is dataclasses.MISSING and item.default_factory is dataclasses.MISSING:
        return '**required**'
    if item.metadata.get('shown'):
        return f'`{item.metadata["shown"]}`'
    value = item.default
    if value is None:
        return '`null`'
    if isinstance(value, bool):
        return f'`{str(value).lower()}`'
    if isinstance(value, tuple):
        return f'`{list(value)}`'
    return f'`{value!r}`' if isinstance(value, str) else f'`{value:g}`' \
        if isinstance(value, float) else f'`{value}`'


def _bounds_text(spec: Mapping[str, Any]) -> str:
    parts = []
    if spec['choices'] is not None:
        parts.append(' or '.join(f'`{choice}`' for choice in spec['choices']))
    if spec['above'] is not None:
        parts.append(f'> {spec["above"]:g}')
    if spec['below'] is not None:
        parts.append(f'< {spec["below"]:g}')
    if spec['minimum'] is not None:
        parts.append(f'>= {spec["minimum"]:g}')
    if spec['maximum'] is not None:
        parts.append(f'<= {spec["maximum"]:g}')
    return ', '.join(parts)
