"""Bad scenarios are refused by the mission runner before any node starts, naming the field."""
from __future__ import annotations

import copy
import io
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from pdf_planner.runner import (cli as runner_cli, layout as runner_layout,
                                mission as runner_mission, security as runner_security,
                                supervision as runner_supervision)
from pdf_planner.core.scenario import default_scenario_path

BAD_FIELDS = [
    ('fleet', 'fov_radius_m', 0.0, 'fleet.fov_radius_m'),                 # r <= 0
    ('fleet', 'count', 0, 'fleet.count'),                                 # n < 1
    ('fleet', 'speed_mps', 5.0, 'fleet.speed_mps'),                       # above the vehicle's
    ('obstacles', 'polygons_m', [[[95000.0, 1000.0], [99000.0, 1000.0], [99000.0, 5000.0]]],
     'obstacles.polygons_m'),                                             # outside W
    ('track_detection', 'grid_cells', 'big', 'track_detection.grid_cells'),
    ('track_detection', 'required_detections', '3', 'track_detection.required_detections'),
    ('track_detection', 'start_stride', 1000, 'start_stride'),
    ('track_detection', 'formula', 'gauss', 'track_detection.formula'),
    ('mixture', 'components', 5, 'mixture.components'),
    ('optimizer', 'random_starts', -1, 'optimizer.random_starts'),
    ('current', 'hidden_units', 'x', 'current.hidden_units'),
    ('current', 'source', 'radar', 'current.source'),
    ('planner', 'repulsion_gain', float('nan'), 'planner.repulsion_gain'),
    ('planner', 'escape', 3, 'planner.escape'),
    ('vehicle', 'mass_kg', None, 'vehicle.mass_kg'),
    ('time', 'step_s', -1.0, 'time.step_s'),
    ('roi', 'length_x_m', 'wide', 'roi.length_x_m'),
]


def paper_raw() -> dict:
    """The paper's scenario as a mapping."""
    return yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))


def write(tmp_path: Path, raw: object) -> Path:
    """Write raw as a scenario YAML file in tmp_path."""
    scenario = tmp_path / 'bad.yaml'
    scenario.write_text(yaml.safe_dump(raw, sort_keys=False), encoding='utf-8')
    return scenario


def refused(tmp_path: Path, raw: object, *extra: str) -> str:
    """Run the runner's command line in-process on raw; return its stderr.

    Asserts exit code 2, no output directory and no node started.
    """
    out = tmp_path / 'run'
    with pytest.MonkeyPatch.context() as patch:
        started: list[str] = []
        patch.setattr(runner_mission, 'start_node', lambda name, *_, **__: started.append(name))
        errors = io.StringIO()
        patch.setattr(sys, 'stderr', errors)
        code = runner_cli.main(['--scenario', str(write(tmp_path, raw)), '--out', str(out),
                                '--no-record', *extra])
    assert code == 2, errors.getvalue()
    assert started == [] and not out.exists(), 'the runner went past validation'
    return errors.getvalue()


def test_refused_through_the_installed_command_line(tmp_path):
    raw = paper_raw()
    raw['fleet']['fov_radius_m'] = -5000.0
    out = tmp_path / 'run'
    result = subprocess.run(
        [sys.executable, '-m', 'pdf_planner.runner', '--scenario',
         str(write(tmp_path, raw)), '--out', str(out)],
        capture_output=True, text=True, timeout=60, env=dict(os.environ))
    assert result.returncode == 2, result.stdout + result.stderr
    assert 'fleet.fov_radius_m' in result.stderr and not out.exists()


def test_every_section_is_validated_before_any_node_starts(tmp_path):
    for section, key, value, field in BAD_FIELDS:
        raw = copy.deepcopy(paper_raw())
        raw[section][key] = value
        case = tmp_path / f'{section}-{key}'
        case.mkdir()
        stderr = refused(case, raw)
        assert field in stderr, (section, key, stderr)


def test_missing_sections_and_fields_are_named(tmp_path):
    for index, (section, key) in enumerate([('roi', None), ('time', None), ('seed', None),
                                            ('time', 'end_s'), ('roi', 'length_x_m'),
                                            ('fleet', 'initial_positions_m')]):
        raw = copy.deepcopy(paper_raw())
        if key is None:
            del raw[section]
        else:
            del raw[section][key]
        case = tmp_path / str(index)
        case.mkdir()
        stderr = refused(case, raw)
        assert (section if key is None else f'{section}.{key}') in stderr, stderr
        assert 'missing' in stderr, stderr


@pytest.mark.parametrize('raw, field', [([1, 2, 3], 'scenario'), ({'name': 'x'}, 'seed')])
def test_malformed_files_are_refused(tmp_path, raw, field):
    assert field in refused(tmp_path, raw)


def test_bad_override_and_flags_are_refused(tmp_path):
    assert 'fleet.count' in refused(tmp_path, paper_raw(), '--set', 'fleet.count=0')
    result = subprocess.run(
        [sys.executable, '-m', 'pdf_planner.runner', '--planners-per-process', '0'],
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and '--planners-per-process' in result.stderr
    result = subprocess.run(
        [sys.executable, '-m', 'pdf_planner.runner', '--live-view', '8765',
         '--no-record'], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and "--live-view: the scene comes from the recorder's " \
        'process; drop --no-record' in result.stderr
    result = subprocess.run(
        [sys.executable, '-m', 'pdf_planner.runner', '--planners-per-process', 'many'],
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and \
        "an integer >= 1, 'auto' or 'simulator', got 'many'" in result.stderr
    result = subprocess.run(
        [sys.executable, '-m', 'pdf_planner.runner', '--domain-id', '500'],
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and '--domain-id: must be in 0..101' in result.stderr


@pytest.mark.parametrize('factor', ['-1', 'nan', 'inf'])
def test_a_bad_real_time_factor_is_refused_before_anything_starts(factor, capsys):
    with pytest.raises(SystemExit) as stopped:
        runner_cli.parse_arguments(['--max-real-time-factor', factor])
    assert stopped.value.code == 2
    assert '--max-real-time-factor: must be >= 0' in capsys.readouterr().err
    assert runner_cli.parse_arguments(
        ['--max-real-time-factor', '1']).max_real_time_factor == 1.0


@pytest.mark.parametrize('used', ['earlier run', 'file'])
def test_an_output_that_is_not_new_is_refused_untouched(tmp_path, used):
    out = tmp_path / 'run'
    if used == 'file':
        out.write_text('notes', encoding='utf-8')
    else:
        (out / 'bag').mkdir(parents=True)
        (out / 'summary.json').write_text('{"completed": true}', encoding='utf-8')
    with pytest.MonkeyPatch.context() as patch:
        started: list[str] = []
        patch.setattr(runner_mission, 'start_node', lambda name, *_, **__: started.append(name))
        errors = io.StringIO()
        patch.setattr(sys, 'stderr', errors)
        code = runner_cli.main(['--out', str(out), '--hours', '0.1'])
    assert code == 2 and started == [], errors.getvalue()
    assert f'--out {out}: ' in errors.getvalue()
    if used == 'file':
        assert out.read_text(encoding='utf-8') == 'notes'
    else:
        assert sorted(path.name for path in out.iterdir()) == ['bag', 'summary.json']
        assert (out / 'summary.json').read_text(encoding='utf-8') == '{"completed": true}'


def test_an_empty_output_directory_is_used(tmp_path):
    out = tmp_path / 'run'
    out.mkdir()

    def refuse_to_start(name: str, *_, **__) -> None:
        raise OSError(f'{name}: not started in this test')

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(runner_mission, 'start_node', refuse_to_start)
        errors = io.StringIO()
        patch.setattr(sys, 'stderr', errors)
        code = runner_cli.main(['--out', str(out), '--hours', '0.1', '--no-record'])
    assert code == 2 and 'current_field: not started in this test' in errors.getvalue()
    assert (out / 'scenario.yaml').exists()


def test_unknown_fields_are_refused_with_the_nearest_known_name(tmp_path):
    raw = paper_raw()
    raw['planner']['enrgy_weight'] = 4                  # ran with w_E = 1 before
    raw['planer'] = {'energy_weight': 4}                # a misspelt section
    raw['mixture']['components'][2]['key_frames'][1]['meen_m'] = [1.0, 2.0]
    stderr = refused(tmp_path, raw)
    assert "planner.enrgy_weight: unknown field; did you mean 'energy_weight'?" in stderr
    assert "planer: unknown field; did you mean 'planner'?" in stderr
    assert "mixture.components[2].key_frames[1].meen_m: unknown field; did you mean " \
        "'mean_m'?" in stderr
    raw = paper_raw()
    raw['mixture']['weights'] = [1.0 / 12] * 12         # optional, known though not in the file
    case = tmp_path / 'weights'
    case.mkdir()
    assert 'mixture.weights' not in refused(case, raw, '--set', 'fleet.count=0')


@pytest.mark.parametrize('assignment, message', [
    ('time.start_s=abc', "time.start_s: expected a number, got 'abc'"),
    ('time=5', 'time: expected a mapping, got int'),
    ('planner.enrgy_weight=4', "no field 'enrgy_weight'; did you mean 'energy_weight'?"),
    ('name=../../escaped', "name: '../../escaped' is not a plain name"),
    ('fleet.initial_positions_m=[[24000, 30000]]', 'fleet.initial_positions_m'),
])
def test_bad_overrides_are_refused_with_a_reason_not_a_traceback(
        tmp_path, assignment, message):
    stderr = refused(tmp_path, paper_raw(), '--set', assignment, '--hours', '0.01')
    assert message in stderr and 'Traceback' not in stderr


def test_a_start_inside_an_obstacle_or_on_another_auv_is_refused(tmp_path):
    raw = paper_raw()
    raw['fleet']['initial_positions_m'][4] = [24000.0, 30000.0]       # in obstacle 0
    assert 'initial_positions_m[4]' in refused(tmp_path, raw)
    raw = paper_raw()
    raw['fleet']['initial_positions_m'][1] = [8000.0, 8010.0]         # 10 m from AUV 0
    case = tmp_path / 'close'
    case.mkdir()
    assert 'initial_positions_m[1]: 10 m from AUV 0' in refused(case, raw)


def test_a_binary_or_oversized_scenario_is_refused_naming_the_file(tmp_path):
    binary = tmp_path / 'binary.yaml'
    binary.write_bytes(b'\x00\x01\xff\xfe\x00')
    huge = tmp_path / 'huge.yaml'
    raw = paper_raw()
    raw['notes'] = 'x' * (2 << 20)
    huge.write_text(yaml.safe_dump(raw), encoding='utf-8')
    for path, message in ((binary, 'not a UTF-8 text file'), (huge, 'more than a scenario may')):
        errors = io.StringIO()
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr(sys, 'stderr', errors)
            code = runner_cli.main(['--scenario', str(path), '--out', str(tmp_path / 'r')])
        assert code == 2 and str(path) in errors.getvalue() and message in errors.getvalue()


def test_a_keystore_without_the_run_s_enclaves_is_refused_with_the_commands(tmp_path):
    stderr = refused(tmp_path, paper_raw(), '--keystore', str(tmp_path / 'keys'))
    assert f'ros2 security create_keystore {tmp_path / "keys"}' in stderr
    # no recorder (--no-record): current_field, mixture_optimizer and the simulator with its
    # planners, each its enclave
    assert stderr.count('create_enclave') == 3 and '/pdf_planner/simulator' in stderr


def test_with_a_keystore_every_node_starts_in_its_enclave(tmp_path, monkeypatch):
    keystore = tmp_path / 'keys'
    (keystore / 'public').mkdir(parents=True)
    names = ['recorder', 'simulator', 'planners_0-5', 'planners_6-11', 'current_field',
             'mixture_optimizer']
    for name in names:
        (keystore / 'enclaves' / 'pdf_planner' / name.replace('-', '_')).mkdir(parents=True)
    arguments = runner_cli.parse_arguments(['--planners-per-process', '6'])
    assert sorted(runner_layout.node_names(arguments, 12)) == sorted(names)
    for variable in ('ROS_SECURITY_KEYSTORE', 'ROS_SECURITY_ENABLE', 'ROS_SECURITY_STRATEGY'):
        monkeypatch.setenv(variable, '')             # so that teardown takes them away again
    runner_security.use_keystore(keystore, names)
    assert os.environ['ROS_SECURITY_ENABLE'] == 'true'
    assert os.environ['ROS_SECURITY_STRATEGY'] == 'Enforce'
    commands = []
    monkeypatch.setattr(runner_supervision, 'launch', lambda command, *_, **__: commands.append(
        command))
    runner_mission.start_node('planners_0-5', 'planner_group', {}, log_dir=tmp_path,
                              keep_fds=())
    assert commands[0][-2:] == ['--enclave', '/pdf_planner/planners_0_5']


def test_planners_run_in_the_simulators_process_unless_told_otherwise():
    default = runner_cli.parse_arguments([])
    assert default.planners_per_process == 'auto'
    assert runner_layout.group_size('auto') == runner_layout.WITH_SIMULATOR
    assert runner_layout.hosted_planners(default, 12) == list(range(12))
    assert runner_layout.planner_processes(default, 12) == []
    assert runner_layout.fleet_readers(default, 12) == 0     # the recorder has the step feed
    assert runner_layout.node_names(default, 12) == [
        'recorder', 'current_field', 'mixture_optimizer', 'simulator']
    single = runner_cli.parse_arguments(['--planners-per-process', '1'])
    assert runner_layout.hosted_planners(single, 3) == []
    assert runner_layout.planner_processes(single, 3) == [
        ('planner_0', [0]), ('planner_1', [1]), ('planner_2', [2])]
    assert runner_layout.fleet_readers(single, 3) == 3
    grouped = runner_cli.parse_arguments(['--planners-per-process', '51', '--no-record'])
    processes = runner_layout.planner_processes(grouped, 202)
    assert [name for name, _ in processes] == ['planners_0-50', 'planners_51-101',
                                               'planners_102-152', 'planners_153-201']
    assert sorted(auv for _, ids in processes for auv in ids) == list(range(202))
    assert runner_layout.fleet_readers(grouped, 202) == 4
    external = runner_cli.parse_arguments(['--external-planners'])
    assert runner_layout.hosted_planners(external, 12) == []
    assert runner_layout.fleet_readers(external, 12) == 12
