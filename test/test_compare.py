"""scripts/compare.sh's runs: an earlier run of a spec is kept, out of the report's sight."""
from __future__ import annotations

import subprocess

import pytest

from pdf_planner import compare


def test_an_earlier_run_of_a_spec_is_moved_aside_not_overwritten(tmp_path):
    earlier = tmp_path / 'pdf'
    earlier.mkdir()
    (earlier / 'summary.json').write_text('{"completed": false}', encoding='utf-8')
    commands: list[list[str]] = []
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(subprocess, 'call', lambda command: commands.append(command) or 0)
        code = compare.run_mission(compare.RunSpec('pdf', 'PDF planner'), out=tmp_path,
                                   scenario=tmp_path / 'scenario.yaml', hours=0.5,
                                   step_deadline_s=2.0, planners_per_process=1, common=[])
    assert code == 0 and not earlier.exists()
    assert commands[0][commands[0].index('--out') + 1] == str(earlier)
    kept = list((tmp_path / 'previous').iterdir())
    assert [path.name.startswith('pdf-') for path in kept] == [True]
    assert (kept[0] / 'summary.json').read_text(encoding='utf-8') == '{"completed": false}'
    assert list(tmp_path.glob('*/summary.json')) == []       # what the report collects


def test_a_sampled_deployment_runs_as_draws_that_the_report_makes_one_row():
    from pdf_planner.report import DRAW_SUFFIX
    specs = compare.run_specs([4.0], sampled_draws=20)
    draws = [spec for spec in specs if spec.name.startswith('pdf_sampled')]
    assert len(draws) == 20
    assert {DRAW_SUFFIX.match(spec.name)['group'] for spec in draws} == {'pdf_sampled'}
    assert [spec.assignments[-1] for spec in draws] == [f'fleet.sampling_draw={draw}'
                                                        for draw in range(20)]
    # Static sensors sampled from f* are computed by the report beside every run, not run.
    assert not any('planner.mode=static' in spec.assignments
                   and 'fleet.initial_positions=sampled' in spec.assignments for spec in specs)
    assert len({spec.name for spec in specs}) == len(specs)
    with pytest.raises(SystemExit):
        compare.parse_arguments(['--sampled-draws', '-1'])
