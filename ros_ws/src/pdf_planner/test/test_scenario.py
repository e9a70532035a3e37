"""Scenario loading: the paper's mission loads, bad shared sections are refused by field name."""
from __future__ import annotations

import dataclasses
from datetime import datetime, timezone
from pathlib import Path

import pytest
import yaml

from pdf_planner.core.scenario import (ScenarioError, apply_overrides, default_scenario_path,
                                       load_scenario, scenario_from_mapping)
from pdf_planner.core.scenario.settings import field_paths, reference_markdown


def paper_raw() -> dict:
    return yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))


def test_paper_mission_loads_with_the_papers_numbers():
    scenario = load_scenario(default_scenario_path())
    assert (scenario.roi.length_x_m, scenario.roi.length_y_m) == (90000.0, 82510.0)
    assert scenario.time.step_count == 9 * 3600
    assert scenario.settings.fleet.count == 12
    assert scenario.settings.fleet.fov_radius_m == 5000.0
    assert scenario.settings.planner.repulsion_gain == 200.0


@pytest.mark.parametrize(('path', 'value', 'message'), [
    (('roi', 'length_x_m'), -5.0, r'roi\.length_x_m: must be > 0'),
    (('roi', 'length_y_m'), 'wide', r'roi\.length_y_m: expected a number'),
    (('time', 'end_s'), -1.0, r'time\.end_s: must be > time\.start_s'),
    (('time', 'step_s'), 0.0, r'time\.step_s: must be > 0'),
    (('seed',), -3, r'seed: must be >= 0'),
    (('name',), '', r"name: '' is not a plain name"),
    (('name',), '../../escaped', r"name: '\.\./\.\./escaped' is not a plain name"),
    (('name',), '.hidden', r'is not a plain name'),
    (('name',), 3, r'name: 3 is not a plain name'),
    (('time', 'start_utc'), 'June 1st', r'time\.start_utc: expected an ISO 8601 UTC time'),
])
def test_bad_shared_fields_are_refused_by_name(path, value, message):
    raw = paper_raw()
    section = raw
    for key in path[:-1]:
        section = section[key]
    section[path[-1]] = value
    with pytest.raises(ScenarioError, match=message):
        scenario_from_mapping(raw)


REQUIRED_BY_THE_PAPER_SCENARIO = {
    'name', 'seed', 'roi.length_x_m', 'roi.length_y_m', 'time.end_s',
    'fleet.initial_positions_m', 'obstacles.polygons_m', 'mixture.components',
    'roi.lon_east_deg', 'roi.lat_north_deg'}
"""What the paper's scenario must say that the settings' defaults do not: the required fields,
its fleet, obstacles and mixture, and W's east and north bounds (checked, for the reader)."""


def test_the_settings_defaults_are_the_packaged_scenario():
    full = paper_raw()
    minimal: dict = {}
    for dotted in REQUIRED_BY_THE_PAPER_SCENARIO:
        *parents, leaf = dotted.split('.')
        source, target = full, minimal
        for part in parents:
            source, target = source[part], target.setdefault(part, {})
        target[leaf] = source[leaf]
    assert scenario_from_mapping(minimal).settings == scenario_from_mapping(full).settings
    assert scenario_from_mapping(minimal).settings.planner.attraction == 'goals'
    assert scenario_from_mapping(minimal).settings.planner.far_field_pull == 2.0


def test_overrides_name_fields_of_the_tree_even_where_the_scenario_leaves_them_out():
    raw = paper_raw()
    del raw['planner']['cutout']
    changed = apply_overrides(raw, ['planner.cutout=hard', 'current.hfradar.path=[a.nc, b.nc]'])
    settings = scenario_from_mapping(changed).settings
    assert settings.planner.cutout == 'hard' and settings.current.hfradar.path == ('a.nc', 'b.nc')
    with pytest.raises(ScenarioError, match=r"--set planner.cutot: no field 'cutot'; did you mean "
                                            r"'cutout'"):
        apply_overrides(raw, ['planner.cutot=hard'])


def test_missing_section_and_unreadable_file(tmp_path):
    raw = paper_raw()
    del raw['time']
    with pytest.raises(ScenarioError, match=r'^time: missing'):
        scenario_from_mapping(raw)
    with pytest.raises(ScenarioError, match='cannot read'):
        load_scenario(tmp_path / 'absent.yaml')
    broken = tmp_path / 'broken.yaml'
    broken.write_text('roi: [unclosed', encoding='utf-8')
    with pytest.raises(ScenarioError, match='not valid YAML'):
        load_scenario(broken)


def test_overrides_set_nested_fields_and_refuse_unknown_ones():
    raw = apply_overrides(paper_raw(), ['planner.energy_weight=4', 'fleet.count=3'])
    assert raw['planner']['energy_weight'] == 4
    assert raw['fleet']['count'] == 3
    with pytest.raises(ScenarioError, match="no field 'bogus'"):
        apply_overrides(paper_raw(), ['planner.bogus=1'])
    with pytest.raises(ScenarioError, match='expected key=value'):
        apply_overrides(paper_raw(), ['planner.energy_weight'])


@pytest.mark.parametrize('given', ['2012-06-01T01:00:00Z', '2012-06-01 01:00',
                                   '2012-06-01T03:00:00+02:00',
                                   datetime(2012, 6, 1, 1, 0)])     # as YAML parses it
def test_the_start_time_is_taken_as_utc(given):
    raw = paper_raw()
    raw['time']['start_utc'] = given
    assert scenario_from_mapping(raw).time.start_utc == datetime(2012, 6, 1, 1, 0,
                                                                 tzinfo=timezone.utc)
    assert load_scenario(default_scenario_path()).time.start_utc is None


def test_the_scenario_reference_in_docs_is_generated_from_the_tree():
    reference = Path(__file__).resolve().parents[4] / 'docs' / 'scenario.md'
    assert reference.read_text(encoding='utf-8') == reference_markdown(), (
        'docs/scenario.md is stale: '
        'python -m pdf_planner.core.scenario > docs/scenario.md')
    for dotted in field_paths():
        assert f'`{dotted.rpartition(".")[2]}`' in reference_markdown(), dotted


def test_one_function_loads_overrides_validates_and_freezes(tmp_path):
    scenario = load_scenario(default_scenario_path(), ['fleet.count=200', 'planner.cutout=hard'])
    assert scenario.settings.fleet.count == 200 and scenario.settings.planner.cutout == 'hard'
    assert scenario.settings.fleet.initial_positions == 'grid'        # 12 positions listed
    assert any('deploying on the grid' in note for note in scenario.notes)
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.settings.fleet.count = 3
    assert load_scenario(default_scenario_path()).notes == ()
    with pytest.raises(ScenarioError, match='fleet.count: must be >= 1'):
        load_scenario(default_scenario_path(), ['fleet.count=0'])


def test_a_file_is_parsed_once_per_process_until_its_text_changes(tmp_path):
    path = tmp_path / 'mission.yaml'
    raw = yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))
    path.write_text(yaml.safe_dump(raw), encoding='utf-8')
    first = load_scenario(path)
    assert load_scenario(path) is first                 # the planners of a process share it
    raw['fleet']['speed_mps'] = 1.5
    path.write_text(yaml.safe_dump(raw), encoding='utf-8')
    changed = load_scenario(path)
    assert changed is not first and changed.settings.fleet.speed_mps == 1.5
    assert load_scenario(path, ['fleet.speed_mps=1.0']).settings.fleet.speed_mps == 1.0
