"""Tests of the coverage command line: JSON report, overrides, optimization and clear errors."""
from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import yaml

from pdf_planner.core.scenario import default_scenario_path
from pdf_planner.coverage_cli import main


@pytest.fixture
def small_scenario(tmp_path):
    raw = copy.deepcopy(yaml.safe_load(default_scenario_path().read_text(encoding='utf-8')))
    raw['mixture']['components'] = raw['mixture']['components'][:3]
    raw['mixture']['collocation_count'] = 2
    raw['track_detection'].update(grid_cells=[40, 36], heading_samples=8, speed_samples=2,
                                  start_stride=2)
    path = tmp_path / 'small.yaml'
    path.write_text(yaml.safe_dump(raw), encoding='utf-8')
    return path


def run(capsys, *arguments) -> dict:
    assert main([str(argument) for argument in arguments]) == 0
    return json.loads(capsys.readouterr().out)


def test_report_has_both_forms_per_collocation_time(small_scenario, capsys):
    report = run(capsys, '--mixture', small_scenario, '--set', 'fleet.count=20', '--set',
                 'track_detection.required_detections=2', '--set', 'fleet.fov_radius_m=4000')
    assert (report['n'], report['k'], report['r_m']) == (20, 2, 4000.0)
    assert report['times_s'] == [16200.0, 32400.0]
    assert report['kernels'] == 16 and report['start_points'] == 20 * 18
    for formula in ('binomial', 'poisson'):
        assert len(report[formula]) == 2 and all(0.0 < p < 1.0 for p in report[formula])
        assert report[f'{formula}_time_integrated'] == pytest.approx(np.mean(report[formula]))
    assert report['binomial'] != report['poisson']
    np.testing.assert_allclose(report['weights'], 1.0 / 3)
    other = run(capsys, '--mixture', small_scenario, '--set', 'fleet.count=20', '--set',
                'track_detection.required_detections=3', '--set', 'fleet.fov_radius_m=4000')
    assert all(a > b for a, b in zip(report['binomial'], other['binomial']))


def test_optimize_and_monte_carlo(small_scenario, capsys):
    report = run(capsys, '--mixture', small_scenario, '--optimize', '--monte-carlo', 2000,
                 '--time', 1000)
    assert report['times_s'] == [1000.0] and len(report['monte_carlo']) == 1
    optimized = report['optimized']
    weights = np.array(optimized['weights'])
    assert weights.shape == (2, 3)
    np.testing.assert_allclose(weights.sum(axis=1), 1.0)
    assert all(o >= u for o, u in zip(optimized['probability'],
                                      optimized['uniform_probability']))


@pytest.mark.parametrize('arguments, message', [
    (['--time', '-5'], 'argument --time: must be >= 0'),
    (['--monte-carlo', 'many'], "argument --monte-carlo: expected int, got 'many'"),
])
def test_bad_arguments_are_refused_by_name(arguments, message, capsys):
    with pytest.raises(SystemExit) as stopped:
        main(arguments)
    assert stopped.value.code == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize('assignment, message', [
    ('fleet.count=0', 'fleet.count: must be >= 1, got 0'),
    ('fleet.fov_radius_m=-5', 'fleet.fov_radius_m: must be > 0'),
    ('track_detection.required_detections=three', 'track_detection.required_detections: '
     "expected an integer, got 'three'"),
    ('track_detection.grid_cells=[1, 40]', r'track_detection.grid_cells[0]: must be >= 2'),
    ('track_detection.formula=gauss', 'track_detection.formula: expected one of'),
    ('track_detection.formla=poisson', "no field 'formla'; did you mean 'formula'?"),
])
def test_bad_overrides_are_refused_naming_the_field_as_the_runner_does(
        small_scenario, assignment, message, capsys):
    with pytest.raises(SystemExit) as stopped:
        main(['--mixture', str(small_scenario), '--set', assignment])
    assert stopped.value.code == 1
    assert message in capsys.readouterr().err


def test_bad_scenario_file_is_refused_naming_the_field(small_scenario, tmp_path, capsys):
    raw = yaml.safe_load(small_scenario.read_text(encoding='utf-8'))
    raw['mixture']['weights'] = [0.0, 0.0, 0.0]
    bad = tmp_path / 'bad.yaml'
    bad.write_text(yaml.safe_dump(raw), encoding='utf-8')
    for path, message in [(bad, 'mixture.weights: cannot normalize'),
                          (tmp_path / 'missing.yaml', 'cannot read')]:
        with pytest.raises(SystemExit) as stopped:
            main(['--mixture', str(path)])
        assert stopped.value.code == 1
        assert message in capsys.readouterr().err
