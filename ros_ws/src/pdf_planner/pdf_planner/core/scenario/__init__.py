"""Scenario files: load the mission YAML into its settings tree (core.settings), apply
command-line overrides, refuse bad input early."""
from __future__ import annotations

import functools
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import yaml

from pdf_planner.core.scenario.settings import (ScenarioError, ScenarioSettings, as_float, as_int,
                                                as_points, build_settings, field_paths, suggestion)

__all__ = ['MAX_SCENARIO_BYTES', 'Roi', 'Scenario', 'ScenarioError', 'TimeSpan',
           'apply_overrides', 'as_float', 'as_int', 'as_points', 'default_scenario_path',
           'load_scenario', 'package_config_path', 'scenario_from_mapping']

MAX_SCENARIO_BYTES = 1 << 20
"""A scenario file may have at most this many bytes (the paper's has about 12,000)."""

SAFE_LOADER = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
"""yaml.safe_load's loader, in C where PyYAML was built with libyaml."""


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
    """A validated mission: its settings tree, W and the time span as the math takes them, and
    the mapping it was read from (which the bag and the run directory keep; shared by every
    load of the same file in a process, so copy it to change it)."""

    settings: ScenarioSettings
    raw: Mapping[str, Any]
    source_path: Path | None = None
    notes: tuple[str, ...] = ()     # what loading changed beyond the assignments, to tell a user

    @property
    def name(self) -> str:
        """The scenario's name."""
        return self.settings.name

    @property
    def seed(self) -> int:
        """The seed of every random draw of the mission."""
        return self.settings.seed

    @property
    def roi(self) -> Roi:
        """W."""
        return Roi(self.settings.roi.length_x_m, self.settings.roi.length_y_m)

    @property
    def time(self) -> TimeSpan:
        """[t_0, t_f] and t_s."""
        time = self.settings.time
        return TimeSpan(start_s=time.start_s, end_s=time.end_s, step_s=time.step_s,
                        start_utc=time.start_utc)


def scenario_from_mapping(raw: Mapping[str, Any], source_path: Path | None = None) -> Scenario:
    """Validate a scenario already parsed from YAML into its frozen settings tree."""
    return Scenario(settings=build_settings(raw), raw=raw, source_path=source_path)


def load_scenario(path: str | Path, assignments: Sequence[str] = ()) -> Scenario:
    """Read a scenario YAML file (a text file of at most MAX_SCENARIO_BYTES), apply the
    `--set key=value` assignments, validate and freeze it: the one way every node, the runner,
    the reports and the command lines load a scenario.

    A `--set fleet.count=N` that leaves the listed positions of another size deploys the fleet
    on the grid (deploy_counted_fleet), and the scenario's notes say so.

    Raises:
        ScenarioError: naming the file or the first offending field.
    """
    path = Path(path)
    text = scenario_text(path)
    if assignments:
        return _load_scenario(path, text, tuple(assignments))
    return _loaded_scenario(path, text)


def scenario_text(path: Path) -> str:
    """The text of a scenario file: UTF-8, at most MAX_SCENARIO_BYTES (ScenarioError if not)."""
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
    return text


@functools.lru_cache(maxsize=8)
def _loaded_scenario(path: Path, text: str) -> Scenario:
    """The scenario of this text, parsed and validated once per process: every planner node
    of a process loads the same file, and the tree it gives is frozen."""
    return _load_scenario(path, text, ())


def _load_scenario(path: Path, text: str, assignments: tuple[str, ...]) -> Scenario:
    """Parse text (libyaml's safe loader where PyYAML has it), apply the assignments,
    validate."""
    try:
        raw = yaml.load(text, Loader=SAFE_LOADER)
    except yaml.YAMLError as error:
        raise ScenarioError(f'{path}: not valid YAML ({error})') from None
    if not assignments:
        return scenario_from_mapping(raw, source_path=path)
    if not isinstance(raw, Mapping):
        raise ScenarioError(f'scenario: expected a mapping at the top level, got '
                            f'{type(raw).__name__}')
    raw = apply_overrides(raw, assignments)
    note = deploy_counted_fleet(raw, assignments)
    return Scenario(settings=build_settings(raw), raw=raw, source_path=path,
                    notes=(note,) if note else ())


def apply_overrides(raw: Mapping[str, Any], assignments: Sequence[str]) -> dict[str, Any]:
    """A copy of raw with `dotted.key=value` assignments applied (values parsed as YAML); the
    key must name a field of the settings tree, which raw may have left out.

    Raises:
        ScenarioError: an assignment that is not key=value, names no field (with the nearest
            name), or whose value is not YAML.
    """
    result: dict[str, Any] = yaml.safe_load(yaml.safe_dump(dict(raw)))
    known = field_paths()
    for assignment in assignments:
        key, separator, text = assignment.partition('=')
        if not separator or not key:
            raise ScenarioError(f'--set {assignment!r}: expected key=value')
        *parents, leaf = key.split('.')
        if key not in known:
            siblings = [path.rpartition('.')[2] for path in known
                        if path.rpartition('.')[0] == '.'.join(parents)]
            raise ScenarioError(f'--set {key}: no field {leaf!r}' + suggestion(leaf, siblings))
        node: Any = result
        for part in parents:
            if not isinstance(node.get(part), dict):
                node[part] = {}
            node = node[part]
        try:
            node[leaf] = yaml.safe_load(text)
        except yaml.YAMLError as error:
            raise ScenarioError(f'--set {key}: the value is not YAML ({error})') from None
    return result


def deploy_counted_fleet(raw: dict, assignments: Sequence[str]) -> str:
    """Deploy on the grid when `--set fleet.count=N` resized a listed fleet and the command
    line set no positions: so that a fleet of any size runs from the paper's scenario
    directly. Changes raw in place; returns the line that says so ('' if nothing changed)."""
    keys = {assignment.partition('=')[0] for assignment in assignments}
    fleet = raw.get('fleet')
    positions_set = keys & {'fleet.initial_positions', 'fleet.initial_positions_m'}
    if ('fleet.count' not in keys or positions_set or not isinstance(fleet, dict)
            or fleet.get('initial_positions', 'listed') != 'listed'
            or not isinstance(fleet.get('initial_positions_m'), list)
            or len(fleet['initial_positions_m']) == fleet.get('count')):
        return ''
    fleet['initial_positions'] = 'grid'
    return (f"fleet.count = {fleet.get('count')} but {len(fleet['initial_positions_m'])} "
            'positions listed: deploying on the grid (fleet.initial_positions: grid)')


def default_scenario_path() -> Path:
    """The paper's mission shipped with the package (config/paper_mission.yaml)."""
    return package_config_path('paper_mission.yaml')


def package_config_path(name: str) -> Path:
    """A file of the package's config/ directory: in the source tree, else where it is
    installed."""
    here = Path(__file__).resolve()
    for candidate in (here.parents[3] / 'config' / name, here.parents[2] / 'config' / name):
        if candidate.is_file():
            return candidate
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory('pdf_planner')) / 'config' / name
