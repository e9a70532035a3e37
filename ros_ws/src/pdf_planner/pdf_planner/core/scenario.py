"""Scenario files: load the mission YAML, validate the shared sections, refuse bad input early."""
from __future__ import annotations

import difflib
import math
import re
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import yaml


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names the offending field."""


MAX_SCENARIO_BYTES = 1 << 20
"""A scenario file may have at most this many bytes (the paper's has about 12,000)."""

NAME_PATTERN = re.compile(r'[A-Za-z0-9_-][A-Za-z0-9_.-]{0,99}')
"""A scenario's name: a plain file name, since it names the run's directory under runs/."""


def require(section: Mapping[str, Any], key: str, where: str) -> Any:
    """Return section[key], or raise ScenarioError naming `where.key` if it is missing."""
    if not isinstance(section, Mapping):
        raise ScenarioError(f'{where}: expected a mapping, got {type(section).__name__}')
    if key not in section:
        raise ScenarioError(f'{where}.{key}: missing')
    return section[key]


def as_float(value: Any, field: str, *, minimum: float | None = None,
             maximum: float | None = None, strictly_positive: bool = False) -> float:
    """Convert a YAML scalar to a finite float within bounds, or raise ScenarioError."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f'{field}: expected a number, got {value!r}')
    number = float(value)
    if not math.isfinite(number):
        raise ScenarioError(f'{field}: must be finite, got {value!r}')
    if strictly_positive and number <= 0.0:
        raise ScenarioError(f'{field}: must be > 0, got {number:g}')
    if minimum is not None and number < minimum:
        raise ScenarioError(f'{field}: must be >= {minimum:g}, got {number:g}')
    if maximum is not None and number > maximum:
        raise ScenarioError(f'{field}: must be <= {maximum:g}, got {number:g}')
    return number


def fields_from_section(section: Any, where: str, defaults: Any, *,
                        integers: Sequence[str] = (), floats: Sequence[str] = (),
                        nonnegative: Sequence[str] = ()) -> dict[str, Any]:
    """The fields of an optional section (None: all defaults), each validated: integers >= 1,
    floats > 0 (>= 0 for those in nonnegative); a missing one takes defaults' value.

    Raises:
        ScenarioError: naming the section or the field (where.key).
    """
    section = section or {}
    if not isinstance(section, Mapping):
        raise ScenarioError(f'{where}: expected a mapping, got {section!r}')
    values: dict[str, Any] = {}
    for key in integers:
        values[key] = as_int(section.get(key, getattr(defaults, key)), f'{where}.{key}',
                             minimum=1)
    for key in floats:
        values[key] = as_float(section.get(key, getattr(defaults, key)), f'{where}.{key}',
                               minimum=0.0, strictly_positive=key not in nonnegative)
    return values


def as_int(value: Any, field: str, *, minimum: int | None = None) -> int:
    """Convert a YAML scalar to an int no smaller than minimum, or raise ScenarioError."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ScenarioError(f'{field}: expected an integer, got {value!r}')
    if minimum is not None and value < minimum:
        raise ScenarioError(f'{field}: must be >= {minimum}, got {value}')
    return int(value)


def as_points(value: Any, field: str, *, count: int | None = None) -> np.ndarray:
    """Convert a YAML list of [x, y] pairs to a finite (N, 2) float array, or ScenarioError."""
    try:
        points = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as error:
        raise ScenarioError(f'{field}: expected a list of [x, y] pairs ({error})') from None
    if points.ndim != 2 or points.shape[1] != 2:
        raise ScenarioError(f'{field}: expected a list of [x, y] pairs, got shape {points.shape}')
    if not np.all(np.isfinite(points)):
        raise ScenarioError(f'{field}: contains NaN or inf')
    if count is not None and len(points) != count:
        raise ScenarioError(f'{field}: expected {count} points, got {len(points)}')
    return points


@dataclass(frozen=True)
class Roi:
    """The rectangular region of interest W = [0, L1] x [0, L2] in local metres (paper Sec. II)."""

    length_x_m: float
    length_y_m: float

    def contains(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask of the (N, 2) points that lie in W (boundary included)."""
        points = np.asarray(points, dtype=float)
        return ((points[..., 0] >= 0.0) & (points[..., 0] <= self.length_x_m)
                & (points[..., 1] >= 0.0) & (points[..., 1] <= self.length_y_m))


@dataclass(frozen=True)
class TimeSpan:
    """Mission time [t_0, t_f] sampled every step_s seconds."""

    start_s: float
    end_s: float
    step_s: float
    start_utc: datetime | None = None      # the UTC date and time of t_0, where one is given

    @property
    def step_count(self) -> int:
        """Number of integration steps from t_0 to t_f."""
        return int(round((self.end_s - self.start_s) / self.step_s))


@dataclass(frozen=True)
class Scenario:
    """A validated mission: shared sections typed, every section also kept raw for its owner."""

    name: str
    seed: int
    roi: Roi
    time: TimeSpan
    raw: Mapping[str, Any]
    source_path: Path | None = None

    def section(self, key: str) -> Mapping[str, Any]:
        """The raw mapping of one top-level section, or ScenarioError if it is missing."""
        value = require(self.raw, key, 'scenario')
        if not isinstance(value, Mapping):
            raise ScenarioError(f'{key}: expected a mapping, got {type(value).__name__}')
        return value


def parse_roi(section: Mapping[str, Any]) -> Roi:
    """Validate the `roi` section."""
    return Roi(
        length_x_m=as_float(require(section, 'length_x_m', 'roi'), 'roi.length_x_m',
                            strictly_positive=True),
        length_y_m=as_float(require(section, 'length_y_m', 'roi'), 'roi.length_y_m',
                            strictly_positive=True))


def parse_time(section: Mapping[str, Any]) -> TimeSpan:
    """Validate the `time` section: t_0 < t_f and a positive step."""
    start = as_float(require(section, 'start_s', 'time'), 'time.start_s')
    end = as_float(require(section, 'end_s', 'time'), 'time.end_s')
    step = as_float(require(section, 'step_s', 'time'), 'time.step_s', strictly_positive=True)
    if end <= start:
        raise ScenarioError(f'time.end_s: must be > time.start_s ({start:g}), got {end:g}')
    return TimeSpan(start_s=start, end_s=end, step_s=step,
                    start_utc=parse_utc(section.get('start_utc'), 'time.start_utc'))


def parse_utc(value: Any, field: str) -> datetime | None:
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
            raise ScenarioError(f'{field}: expected an ISO 8601 UTC time such as '
                                f'2012-06-01T00:00:00Z, got {value!r}') from None
    if moment.tzinfo is None:
        return moment.replace(tzinfo=timezone.utc)
    return moment.astimezone(timezone.utc)


def scenario_from_mapping(raw: Mapping[str, Any], source_path: Path | None = None) -> Scenario:
    """Validate a scenario already parsed from YAML."""
    if not isinstance(raw, Mapping):
        raise ScenarioError(
            f'scenario: expected a mapping at the top level, got {type(raw).__name__}')
    name = require(raw, 'name', 'scenario')
    if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name):
        raise ScenarioError(f'name: {name!r} is not a plain name (up to 100 letters, digits, '
                            "'_', '-' and '.', not starting with '.'): it names the run's "
                            'directory under runs/')
    return Scenario(
        name=name,
        seed=as_int(require(raw, 'seed', 'scenario'), 'seed', minimum=0),
        roi=parse_roi(require(raw, 'roi', 'scenario')),
        time=parse_time(require(raw, 'time', 'scenario')),
        raw=raw,
        source_path=source_path)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario YAML file (a text file of at most MAX_SCENARIO_BYTES)."""
    path = Path(path)
    try:
        size = path.stat().st_size
        if size > MAX_SCENARIO_BYTES:
            raise ScenarioError(f'{path}: {size} bytes, more than a scenario may have '
                                f'({MAX_SCENARIO_BYTES}); data such as HF-radar currents go in '
                                'files of their own, which the scenario names')
        text = path.read_text(encoding='utf-8')
    except OSError as error:
        raise ScenarioError(f'{path}: cannot read ({error.strerror})') from None
    except UnicodeDecodeError as error:
        raise ScenarioError(f'{path}: not a UTF-8 text file ({error.reason} at byte '
                            f'{error.start})') from None
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ScenarioError(f'{path}: not valid YAML ({error})') from None
    return scenario_from_mapping(raw, source_path=path)


def apply_overrides(raw: Mapping[str, Any], assignments: Sequence[str]) -> dict[str, Any]:
    """Return a copy of raw with `dotted.key=value` assignments applied (values parsed as YAML)."""
    result: dict[str, Any] = yaml.safe_load(yaml.safe_dump(dict(raw)))
    for assignment in assignments:
        key, separator, text = assignment.partition('=')
        if not separator or not key:
            raise ScenarioError(f'--set {assignment!r}: expected key=value')
        *parents, leaf = key.split('.')
        node: Any = result
        for part in parents:
            if not isinstance(node, dict) or part not in node:
                raise ScenarioError(f'--set {key}: no section {part!r}')
            node = node[part]
        if not isinstance(node, dict) or leaf not in node:
            raise ScenarioError(f'--set {key}: no field {leaf!r}'
                                + (suggestion(leaf, node) if isinstance(node, dict) else ''))
        try:
            node[leaf] = yaml.safe_load(text)
        except yaml.YAMLError as error:
            raise ScenarioError(f'--set {key}: the value is not YAML ({error})') from None
    return result


def suggestion(key: str, known: Iterable[str]) -> str:
    """'; did you mean X?' for the known name closest to key ('' if none is close)."""
    close = difflib.get_close_matches(key, [str(name) for name in known], n=1, cutoff=0.6)
    return f'; did you mean {close[0]!r}?' if close else ''


def unknown_fields(raw: Any, reference: Any, *, where: str = '',
                   optional: frozenset[str] = frozenset()) -> list[str]:
    """The fields of raw that reference (the packaged scenario, which has every field) lacks,
    each as 'dotted.name: unknown field; did you mean ...?'; dotted names in optional are
    known too. Lists of mappings are checked item by item against the reference's items."""
    problems = []
    if isinstance(raw, Mapping) and isinstance(reference, Mapping):
        for key, value in raw.items():
            path = f'{where}.{key}' if where else str(key)
            if key in reference:
                problems += unknown_fields(value, reference[key], where=path, optional=optional)
            elif path not in optional:
                problems.append(f'{path}: unknown field{suggestion(str(key), reference)}')
    elif isinstance(raw, list) and isinstance(reference, list):
        items = [item for item in reference if isinstance(item, Mapping)]
        if items:
            merged = {key: value for item in items for key, value in item.items()}
            for index, value in enumerate(raw):
                problems += unknown_fields(value, merged, where=f'{where}[{index}]',
                                           optional=optional)
    return problems


def default_scenario_path() -> Path:
    """The paper's mission shipped with the package (config/paper_mission.yaml)."""
    return package_config_path('paper_mission.yaml')


def package_config_path(name: str) -> Path:
    """A file of the package's config/ directory: in the source tree, else where it is
    installed."""
    here = Path(__file__).resolve()
    for candidate in (here.parents[2] / 'config' / name, here.parents[1] / 'config' / name):
        if candidate.is_file():
            return candidate
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory('pdf_planner')) / 'config' / name
