"""Report generation from tiny bags written with BagWriter: every figure, table and metric."""
from __future__ import annotations

import csv
import json
import re
import warnings
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import yaml
from builtin_interfaces.msg import Time

from pdf_planner.bag import BagWriter
from pdf_planner.core.ocean.network import CurrentModel
from pdf_planner.core.geometry.geodesy import GeoFrame
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.scenario import default_scenario_path, scenario_from_mapping
from pdf_planner.core.scenario.settings import RoiSettings
from pdf_planner.msgs.current import encode_current_model
from pdf_planner.msgs.fleet import encode_fleet_state
from pdf_planner.msgs.mixture import encode_mixture
from pdf_planner.core.evaluation.metrics import mean_and_standard_error
from pdf_planner.report import (STATIC_DRAWS, fig5_times, load_run, main, run_metrics,
                                time_to_half_sampled, write_table)

END_S = 4200.0
STEP_S = 60.0
AUV_COUNT = 3


def network() -> CurrentModel:
    """A small eq.-20 network over the paper's ROI and 9 h."""
    rng = np.random.default_rng(4)
    return CurrentModel(w1=rng.normal(size=(3, 3)), b1=rng.normal(size=3),
                        w2=rng.normal(size=(2, 3)), b2=rng.normal(size=2),
                        input_min=[0.0, 0.0, 0.0], input_max=[90000.0, 82510.0, 32400.0],
                        target_min=[-0.3, -0.2], target_max=[0.3, 0.2])


def write_run(directory: Path, *, current: dict | None = None, speed_mps: float = 2.0,
              offset_m: float = 0.0, spacing_m: float = 20000.0, component: int | None = None,
              end_s: float = END_S, **planner: object) -> None:
    """A run directory: scenario, summary.json and a bag of AUVs on straight eastward lines at
    speed_mps (0: they stay), spacing_m apart north-south from offset_m north; current: fields
    of the scenario's current section to change; component: f* that one mixture component;
    end_s: the run's length."""
    raw = yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))
    raw['time']['end_s'] = end_s
    raw['current'].update(current or {})
    raw['fleet']['count'] = AUV_COUNT
    raw['fleet']['initial_positions_m'] = raw['fleet']['initial_positions_m'][:AUV_COUNT]
    raw['planner'].update(planner)
    if component is not None:
        raw['mixture']['weights'] = [float(index == component)
                                     for index in range(len(raw['mixture']['components']))]
    directory.mkdir(parents=True)
    scenario_path = directory / 'scenario.yaml'
    scenario_path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding='utf-8')
    scenario = scenario_from_mapping(raw)
    mixture = MixtureSchedule.from_scenario(scenario).at(0.0)
    speed = 1.0 + float(raw['planner']['energy_weight'])
    with BagWriter(directory / 'bag', scenario_path=scenario_path) as writer:
        writer.add_topic('/goal_pdf', 'pdf_planner_msgs/msg/GaussianMixture')
        writer.add_topic('/fleet_state', 'pdf_planner_msgs/msg/FleetState')
        writer.add_topic('/current_model', 'pdf_planner_msgs/msg/CurrentModelInfo')
        writer.write_message('/current_model', encode_current_model(network(), version=1),
                             log_time_ns=0)
        writer.write_message('/goal_pdf', encode_mixture(
            mixture, time_s=0.0, valid_until_s=end_s + 60.0, stamp=Time(),
            track_detection_probability=0.05), log_time_ns=0)
        for step, time_s in enumerate(np.arange(0.0, end_s + 1.0, STEP_S)):
            stamp = Time(sec=int(time_s))
            auvs = np.arange(AUV_COUNT)
            positions = np.column_stack([np.full(AUV_COUNT, 10000.0 + speed_mps * time_s),
                                         spacing_m * (auvs + 1) + offset_m])
            writer.write('/fleet_state', encode_fleet_state(
                stamp=stamp, step=step, obstacles_known=0, auv_ids=auvs[::-1],
                positions_m=positions[::-1], ground_velocity_mps=np.zeros((AUV_COUNT, 2)),
                body_velocity_mps=np.zeros((AUV_COUNT, 2)), headings_rad=np.zeros(AUV_COUNT),
                yaw_rate_radps=np.zeros(AUV_COUNT),
                energy=np.full(AUV_COUNT, speed * speed * time_s),
                active=np.ones(AUV_COUNT, dtype=bool), stale=np.zeros(AUV_COUNT, dtype=bool)),
                log_time_ns=int(time_s * 1e9))
    (directory / 'summary.json').write_text(json.dumps(
        {'collision_count': 0, 'real_time_factor': 42.0}), encoding='utf-8')


def test_a_comparison_directory_gives_every_figure_and_the_table(tmp_path, capsys):
    write_run(tmp_path / 'pdf')
    write_run(tmp_path / 'wf0', attraction_weight=0.0)
    write_run(tmp_path / 'pdf_equal_weights')
    write_run(tmp_path / 'wf0_equal_weights', attraction_weight=0.0)
    write_run(tmp_path / 'we_4', energy_weight=4.0)
    assert main([str(tmp_path), '--tracks-per-time', '200']) == 0
    progress = [line.split(' (')[0] for line in capsys.readouterr().out.splitlines()]
    assert progress[:5] == [f'[report] metrics {index}/5: {name}' for index, name in enumerate(
        ['pdf', 'pdf_equal_weights', 'we_4', 'wf0', 'wf0_equal_weights'], start=1)]
    assert progress[5] == '[report] the table and figures'
    out = tmp_path / 'report'
    for name in ('fig3_current.png', 'fig4_pdf.png', 'fig5_positions.png',
                 'fig6_trajectories_wf0.png', 'fig6_trajectories_wf0_equal_weights.png',
                 'fig7_energy.png', 'fig_track_detection.png', 'fig_following.png'):
        assert (out / name).stat().st_size > 10000, name
        assert f'({name})' in (out / 'report.md').read_text(encoding='utf-8')
    assert f'Fig. 4: goal PDF at t = {END_S / 3600.0:.2f} h' in (    # the run ends before 2 h
        out / 'report.md').read_text(encoding='utf-8')
    rows = list(csv.DictReader((out / 'metrics.csv').open(encoding='utf-8')))
    assert sorted(row['run'] for row in rows) == ['pdf', 'pdf_equal_weights', 'we_4', 'wf0',
                                                  'wf0_equal_weights']
    metrics = json.loads((tmp_path / 'we_4' / 'metrics.json').read_text(encoding='utf-8'))
    assert metrics['energy_total'] == pytest.approx(AUV_COUNT * 25.0 * END_S)
    assert metrics['min_auv_separation_m'] == pytest.approx(20000.0)
    assert metrics['fov_overlap_mean'] == 0.0
    assert metrics['series']['track_start_s'] == [0.0, 600.0]
    assert 0.0 <= metrics['track_detection_mean'] <= 1.0
    assert metrics['real_time_factor'] == 42.0
    assert metrics['attraction'] == 'goals' and metrics['inactive_at_end'] == 0
    series = metrics['series']
    assert len(series['fov_mass']) == len(series['sample_s']) == len(series['fov_overlap'])
    for key in ('fov_pdf_mass_final', 'sampled_fov_pdf_mass_final', 'energy_distance_final_m',
                'sampled_energy_distance_final_m'):
        assert metrics[key] > 0.0, key
    assert 0.0 < metrics['sampled_fov_pdf_mass_final'] < 1.0
    assert metrics['energy_distance_final_m'] > metrics['sampled_energy_distance_final_m']
    header = (out / 'metrics.md').read_text(encoding='utf-8').splitlines()[0]
    assert 'P, tracks on station' in header and 'energy distance to f*' in header


def test_draws_of_a_run_are_one_row_and_static_baselines_stand_beside_every_run(tmp_path):
    for draw in range(3):
        write_run(tmp_path / f'pdf_sampled_d{draw:02d}', offset_m=2000.0 * draw, component=5)
    write_run(tmp_path / 'static', speed_mps=0.0, spacing_m=3000.0, offset_m=30000.0,
              component=5)
    names = ['pdf_sampled_d00', 'pdf_sampled_d01', 'pdf_sampled_d02', 'static']
    baselines: dict = {}
    rows = [run_metrics(load_run(tmp_path / name), tracks_per_time=200, seed=7,
                        baselines=baselines) for name in names]
    draws, static = rows[:3], rows[3]
    # Sensors that never move: the baseline computed from their positions is the run itself.
    assert static['static_start_detection'] == pytest.approx(static['track_detection_mean'],
                                                             abs=1e-12)
    assert static['track_detection_mean'] > 0.0
    assert static['gain_over_static_start'] == pytest.approx(0.0, abs=1e-12)
    # One f* and one fleet size: every run has the same static-sampled draws, computed once.
    assert len(baselines) == 1
    assert static['static_sampled_draws'] == STATIC_DRAWS >= 20
    for row in draws:
        for key in ('static_sampled_detection', 'static_sampled_detection_stderr',
                    'static_sampled_fov_pdf_mass_final'):
            assert row[key] == static[key], key
    assert static['static_sampled_detection_stderr'] > 0.0
    assert 0.0 < static['static_sampled_fov_pdf_mass_final'] < 1.0
    out = tmp_path / 'report'
    out.mkdir()
    table = write_table(rows, out).splitlines()
    assert sorted(row['run'] for row in csv.DictReader(
        (out / 'metrics.csv').open(encoding='utf-8'))) == names
    header = [cell.strip() for cell in table[0].strip('|').split('|')]
    cells = {line.split('|')[1].strip(): [cell.strip() for cell in line.strip('|').split('|')]
             for line in table[2:]}
    assert sorted(cells) == ['pdf_sampled', 'static']
    row = dict(zip(header, cells['pdf_sampled']))
    mean, error = mean_and_standard_error([entry['track_detection_mean'] for entry in draws])
    assert row['draws'] == '3'
    assert row['mean P(track detected)'] == f'{mean:.3f}'
    assert cells['pdf_sampled'][header.index('mean P(track detected)') + 1] == f'{error:.3f}'
    gains = [entry['track_detection_mean'] - entry['static_start_detection'] for entry in draws]
    assert row['gain over them'] == f'{np.mean(gains):+.3f}'


def test_transit_ends_when_the_fov_mass_first_reaches_half_the_sampled_level():
    times = np.array([0.0, 600.0, 1200.0, 1800.0])
    sampled = np.full(4, 0.7)
    assert time_to_half_sampled(times, np.array([0.0, 0.2, 0.36, 0.9]), sampled) == 1200.0
    assert time_to_half_sampled(times, np.array([0.4, 0.0, 0.0, 0.0]), sampled) == 0.0
    assert time_to_half_sampled(times, np.zeros(4), sampled) is None


def test_a_run_carries_the_served_network_and_its_fleet_sorted_by_id(tmp_path):
    write_run(tmp_path / 'pdf')
    run = load_run(tmp_path / 'pdf')
    assert run.current_model is not None
    assert run.current_model.model_id == network().model_id
    np.testing.assert_array_equal(run.positions_m[0, :, 1], 20000.0 * (np.arange(AUV_COUNT) + 1))


def test_runs_shorter_than_a_track_get_a_report_that_says_so(tmp_path):
    write_run(tmp_path / 'pdf', end_s=1800.0)       # Delta T is the scenario's 1 h
    with warnings.catch_warnings():
        warnings.simplefilter('error')              # no empty legend, nothing else warned
        assert main([str(tmp_path), '--tracks-per-time', '50']) == 0
    out = tmp_path / 'report'
    assert (out / 'fig_track_detection.png').stat().st_size > 10000
    assert 'Fig. 4: goal PDF at t = 0.50 h' in (out / 'report.md').read_text(encoding='utf-8')
    metrics = json.loads((tmp_path / 'pdf' / 'metrics.json').read_text(encoding='utf-8'))
    assert metrics['series']['track_start_s'] == []


def test_a_directory_without_runs_is_an_error_not_a_traceback(tmp_path, capsys):
    assert main([str(tmp_path)]) == 2
    assert 'no summary.json' in capsys.readouterr().err


def test_fig5_keeps_the_paper_times_or_fills_to_a_short_run_end():
    assert fig5_times(32400.0) == [720.0, 12600.0, 23400.0, 32400.0]
    assert fig5_times(7200.0) == pytest.approx([720.0, 2880.0, 5040.0, 7200.0])


HF_LONS = np.arange(-74.2, -72.9, 0.1)
HF_LATS = np.arange(38.5, 39.45, 0.1)
HF_CURRENT_MPS = (0.2, -0.1)


def write_hfradar_totals(path: Path) -> None:
    """Hourly totals over W at 0, 1 and 2 h in RU COOL's layout: (time, z, lat, lon), cm/s,
    a uniform current HF_CURRENT_MPS."""
    with netCDF4.Dataset(path, 'w') as nc:
        for name, size in (('time', 3), ('z', 1), ('lat', len(HF_LATS)), ('lon', len(HF_LONS))):
            nc.createDimension(name, size)
        time = nc.createVariable('time', 'f8', ('time',))
        time.units = 'hours since 2018-03-01 00:00:00'
        time[:] = [0.0, 1.0, 2.0]
        nc.createVariable('lat', 'f4', ('lat',))[:] = HF_LATS
        nc.createVariable('lon', 'f4', ('lon',))[:] = HF_LONS
        for name, value in zip(('u', 'v'), HF_CURRENT_MPS):
            variable = nc.createVariable(name, 'f4', ('time', 'z', 'lat', 'lon'),
                                         fill_value=-999.0)
            variable.units = 'cm/s'
            variable[:] = np.full((3, 1, len(HF_LATS), len(HF_LONS)), 100.0 * value)


def test_fig3_on_hfradar_gives_the_network_error_over_the_measured_cells_each_hour(tmp_path):
    write_hfradar_totals(tmp_path / 'totals.nc')
    write_run(tmp_path / 'pdf', current={'source': 'hfradar', 'hfradar': {
        'path': str(tmp_path / 'totals.nc'), 'max_time_gap_s': 7200.0}})
    assert main([str(tmp_path), '--tracks-per-time', '50']) == 0
    assert (tmp_path / 'report' / 'fig3_current.png').stat().st_size > 10000
    text = (tmp_path / 'report' / 'report.md').read_text(encoding='utf-8')
    rows = re.findall(r'^\| (\d+\.\d\d) \| (\d+\.\d+) \| (\d+) \|$', text, flags=re.MULTILINE)
    assert [row[0] for row in rows] == ['0.00', '1.00']      # the mission's data times
    frame = GeoFrame.from_roi(RoiSettings(length_x_m=90000.0, length_y_m=82510.0))
    lon, lat = np.meshgrid(HF_LONS.astype('f4'), HF_LATS.astype('f4'))
    x_m, y_m = frame.to_local_m(lon.astype(float).ravel(), lat.astype(float).ravel())
    inside = (x_m >= 0.0) & (x_m <= 90000.0) & (y_m >= 0.0) & (y_m <= 82510.0)
    cells = np.column_stack([x_m[inside], y_m[inside]])
    for (hour, rms, count) in rows:
        error = network().predict(cells, float(hour) * 3600.0) - np.array(HF_CURRENT_MPS)
        assert int(count) == len(cells)
        assert float(rms) == pytest.approx(np.sqrt(np.mean(np.sum(error ** 2, axis=1))),
                                           abs=6e-4)
