"""Faults through the mission runner: kill -9 a planner, the current field, the recorder; ^C."""
from __future__ import annotations

import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

import pytest
import yaml
from rosbags.rosbag2 import Reader

from mission_fixtures import small_scenario
from pdf_planner.runner import (cli as runner_cli, mission as runner_mission,
                                supervision as runner_supervision)
from pdf_planner.bag import read_bag, recover_bag

KILLED_AUV = 1


@pytest.fixture(scope='module')
def environment(tmp_path_factory) -> dict[str, str]:
    """The runner's environment: a current-model cache shared by this module's missions."""
    return {**os.environ, 'XDG_CACHE_HOME': str(tmp_path_factory.mktemp('cache'))}


def node_processes(out: Path) -> dict[str, tuple[int, list[str]]]:
    """{executable name or planner_<id>: (pid, argv)} of the node processes of this run."""
    found = {}
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = [part.decode(errors='replace')
                    for part in (entry / 'cmdline').read_bytes().split(b'\0') if part]
        except OSError:
            continue
        if not any(str(out) in part for part in argv) or 'pdf_planner.runner' in argv:
            continue
        program = next((Path(part).name for part in argv if '/lib/pdf_planner/' in part), None)
        if program == 'planner':
            program = f'planner_{next(p for p in argv if p.startswith("auv_id:=")).split("=")[1]}'
        if program:
            found[program] = (int(entry.name), argv)
    return found


def progress_times(runner: subprocess.Popen, lines: list[str]):
    """Yield the simulated time of each progress line of the runner's output."""
    assert runner.stdout is not None
    for line in runner.stdout:
        lines.append(line)
        if 't_sim=' in line:
            yield float(line.split('t_sim=')[1].split('/')[0])


def start_runner(scenario: Path, out: Path, environment: dict[str, str],
                 *extra: str) -> subprocess.Popen:
    """The mission runner on scenario, output in out, its stdout piped."""
    return subprocess.Popen(
        [sys.executable, '-m', 'pdf_planner.runner', '--scenario', str(scenario),
         '--out', str(out), '--step-deadline', '2', *extra],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=environment)


def planner_log(out: Path) -> str:
    """The log of the killed AUV's planner (both of its processes: the runner appends)."""
    log = out / 'logs' / f'planner_{KILLED_AUV}.log'
    return log.read_text(encoding='utf-8', errors='replace')


def restart(argv: list[str], log_path: Path, environment: dict[str, str]) -> subprocess.Popen:
    """Start a killed node again with the same command line (as an operator would)."""
    with log_path.open('w', encoding='utf-8') as log:
        return subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, env=environment,
                                start_new_session=True)


def test_planner_current_field_and_recorder_killed_mission_goes_on(tmp_path, environment):
    scenario = small_scenario(tmp_path, auv_count=3, end_s=32400.0,   # never reached: SIGINT
                              track_detection={'grid_cells': [32, 32]},
                              planner={'current_horizon_s': 60.0})
    out = tmp_path / 'run'
    runner = start_runner(scenario, out, environment, '--planners-per-process', '1')
    lines: list[str] = []
    restarted: list[subprocess.Popen] = []
    marks: dict[str, float] = {}
    try:
        for index, t_sim in enumerate(t for t in progress_times(runner, lines) if t > 0.0):
            nodes = node_processes(out)
            if index == 0:
                pid, planner_argv = nodes[f'planner_{KILLED_AUV}']
                os.kill(pid, signal.SIGKILL)
                marks['planner_killed'] = t_sim
            elif index == 1:
                restarted.append(restart(planner_argv, tmp_path / 'planner_again.log',
                                         environment))
                marks['planner_restarted'] = t_sim
                pid, field_argv = nodes['current_field']
                os.kill(pid, signal.SIGKILL)
                marks['field_killed'] = t_sim
            elif index == 3:
                restarted.append(restart(field_argv, tmp_path / 'field_again.log', environment))
                marks['field_restarted'] = t_sim
            elif index == 4:
                os.kill(nodes['recorder'][0], signal.SIGKILL)
                marks['recorder_killed'] = t_sim
            elif index == 5:
                runner.send_signal(signal.SIGINT)
                marks['interrupted'] = t_sim
        assert runner.wait(timeout=60) == 130, ''.join(lines)
    finally:
        for process in [runner, *restarted]:
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
                process.wait(timeout=30)
    assert 'interrupted' in marks, (marks, ''.join(lines))
    assert node_processes(out).keys() <= {'planner_1', 'current_field'}

    simulator_log = (out / 'logs' / 'simulator.log').read_text(encoding='utf-8')
    assert f'planner of AUV {KILLED_AUV} missed step' in simulator_log
    assert f'auv {KILLED_AUV}: planner back after being stale' in simulator_log
    assert (out / 'summary.json').exists(), ''.join(lines)      # the runner says why not
    summary = json.loads((out / 'summary.json').read_text(encoding='utf-8'))
    assert summary['completed'] is False
    assert summary['stale_planners_at_end'] == [], summary['stale_planners_at_end']

    planner_logs = [(out / 'logs' / f'planner_{auv}.log').read_text(encoding='utf-8')
                    for auv in (0, 2)]
    planner_logs.append((tmp_path / 'planner_again.log').read_text(encoding='utf-8'))
    assert any('current service silent' in log for log in planner_logs), marks
    assert any('current service back' in log for log in planner_logs), marks

    bag = out / 'bag'                # the recorder was killed: the runner mended its bag
    mended = [line for line in lines if f'bag {bag} mended: ' in line]
    assert mended, ''.join(lines)
    report = recover_bag(bag)
    assert report.was_finalized and report.message_count > 0
    with Reader(bag) as reader:
        assert reader.message_count == report.message_count
    assert f'{report.message_count} messages kept' in mended[0]
    states = [state for _, _, _, state in read_bag(bag, topics=['/fleet_state'])]
    steps = [state.step for state in states]
    assert steps == list(range(len(steps)))
    assert any(state.stale[KILLED_AUV] for state in states)       # the others are told
    assert not states[-1].stale[KILLED_AUV]
    # While its planner is down the AUV flies its last command: with three AUVs the outage
    # lasts thousands of simulated seconds, enough to reach the ROI's edge, which the
    # simulator must then report. Nothing else may collide.
    unsteered = {float(state.step) for state in states if state.stale[KILLED_AUV]}
    for event in summary['collisions']:
        assert (event['kind'], event['auv_id']) == ('boundary', KILLED_AUV), summary['collisions']
        assert min(unsteered) <= event['time_s'] - 1.0 <= max(unsteered) + 1.0, (
            event, min(unsteered), max(unsteered))
    assert summary['collision_count'] == len(summary['collisions'])
    # At most the open chunk is lost: flush_period_s = 1 s of wall time, i.e. about one
    # real-time factor's worth of steps (two, for the lag between the kill and its mark).
    fastest = max(float(line.split('rtf=')[1].split()[0]) for line in lines if 'rtf=' in line)
    assert steps[-1] >= marks['recorder_killed'] - 2.0 * max(fastest, 100.0), (steps[-1], marks)
    commands = [(message.step, message.auv_id) for topic, _, _, message in read_bag(bag)
                if topic == f'/auv_{KILLED_AUV}/heading_command']
    answered = [step for step, _ in commands]
    gap = [step for step in range(int(marks['planner_killed']), int(marks['planner_restarted']))
           if step not in answered]
    assert gap, 'the killed planner kept answering'
    rejoined = min(step for step in answered if step > marks['planner_restarted'] - 100.0
                   and step > max(gap))
    behind = max(map(int, re.findall(r'\((\d+) out-of-step commands dropped', simulator_log)),
                 default=0)
    print(f'planner of AUV {KILLED_AUV}: killed at t_sim >= {marks["planner_killed"]:.0f} s, '
          f'restarted at t_sim ~ {marks["planner_restarted"]:.0f} s, first answer for step '
          f'{rejoined}, {behind} queued steps answered late before it was taken back; '
          f'marks {marks}')


def test_ctrl_c_on_the_runner_finalizes_everything(tmp_path, environment):
    scenario = small_scenario(tmp_path, auv_count=4, end_s=32400.0,   # never reached: SIGINT
                              track_detection={'grid_cells': [32, 32]})
    out = tmp_path / 'run'
    runner = start_runner(scenario, out, environment, '--planners-per-process', '2')
    lines: list[str] = []
    try:
        for t_sim in progress_times(runner, lines):
            if t_sim > 0.0:
                assert set(node_processes(out)) == {
                    'recorder', 'current_field', 'mixture_optimizer', 'planner_group',
                    'simulator'}
                runner.send_signal(signal.SIGINT)
                break
        assert runner.wait(timeout=60) == 130, ''.join(lines)
    finally:
        if runner.poll() is None:
            runner.kill()
    assert runner.stdout is not None
    lines.extend(runner.stdout)
    assert node_processes(out) == {}, ''.join(lines)
    assert not any('killed' in line for line in lines), ''.join(lines)
    summary = json.loads((out / 'summary.json').read_text(encoding='utf-8'))
    assert summary['completed'] is False and 0.0 < summary['simulated_s'] < 32400.0
    metadata = yaml.safe_load((out / 'bag' / 'metadata.yaml').read_text(encoding='utf-8'))
    assert metadata['rosbag2_bagfile_information']['message_count'] > 0
    with Reader(out / 'bag') as reader:
        assert '/fleet_state' in {connection.topic for connection in reader.connections}
    assert (out / 'logs' / 'planners_0-1.log').stat().st_size > 0


def test_runner_restarts_a_killed_planner_which_the_others_stop_counting_while_stale(
        tmp_path, environment):
    # Paced at 100x real time: the AUV drives blind on its last command from the kill until the
    # restarted planner answers (imports and DDS discovery: 1-4 s here, over 6 s in a CI run),
    # 200 m per wall second rather than the 1.2 km of an unpaced 3-AUV mission (600 steps/s).
    end_s = 3600.0
    scenario = small_scenario(tmp_path, auv_count=3, end_s=end_s,
                              track_detection={'grid_cells': [32, 32]})
    out = tmp_path / 'run'
    runner = start_runner(scenario, out, environment, '--restart-planners',
                          '--planners-per-process', '1', '--progress-period', '1',
                          '--max-real-time-factor', '100')
    lines: list[str] = []
    stopped_at = killed_at = None
    simulator_log = out / 'logs' / 'simulator.log'
    for t_sim in progress_times(runner, lines):
        if stopped_at is None and t_sim > 0.0:
            # frozen until it misses its deadline (the mission waits for it meanwhile), so that
            # it is surely marked stale before the runner restarts it
            pid = node_processes(out)[f'planner_{KILLED_AUV}'][0]
            os.kill(pid, signal.SIGSTOP)
            stopped_at = t_sim
            deadline = time.monotonic() + 30.0
            while (f'planner of AUV {KILLED_AUV} missed step' not in simulator_log.read_text(
                    encoding='utf-8') and time.monotonic() < deadline):
                time.sleep(0.02)
            os.kill(pid, signal.SIGKILL)
            killed_at = t_sim
    assert runner.wait(timeout=120) == 0, ''.join(lines)
    assert killed_at is not None and killed_at < end_s - 1000.0, ''.join(lines)
    assert any(f'planner_{KILLED_AUV} exited (-9): restarted (restart 1)' in line
               for line in lines), ''.join(lines)
    summary = json.loads((out / 'summary.json').read_text(encoding='utf-8'))
    assert summary['planner_restarts'] == {f'planner_{KILLED_AUV}': 1}
    story = [line for line in simulator_log.read_text(encoding='utf-8').splitlines()
             if 'stale' in line or f'auv {KILLED_AUV}:' in line or 'progress' in line]
    assert summary['stale_planners_at_end'] == [], '\n'.join(
        story[:20] + ['...'] + story[-20:] + [f'summary: {summary}', 'restarted planner:',
                                              planner_log(out)[-3000:]])
    # only the AUV that drove blind on its last command may have run into something
    assert {event['auv_id'] for event in summary['collisions']} <= {KILLED_AUV}, summary

    states = [state for _, _, _, state in read_bag(out / 'bag', topics=['/fleet_state'])]
    flagged = [state.step for state in states if state.stale[KILLED_AUV]]
    assert flagged, 'the killed planner was never marked stale'
    assert min(flagged) >= stopped_at and max(flagged) < end_s   # taken back before the end
    assert not any(state.stale[auv] for state in states for auv in (0, 2))
    answered = {message.step for topic, _, _, message in read_bag(out / 'bag')
                if topic == f'/auv_{KILLED_AUV}/heading_command'}
    simulator_log = simulator_log.read_text(encoding='utf-8')
    assert f'auv {KILLED_AUV}: planner back after being stale' in simulator_log
    # The recorder can lose the restarted planner's first commands: it discovers the new
    # process up to ~2 s of wall time after the simulator does (README, Faults). Later ones
    # (but the final state's, which nothing waits for: the nodes are stopped once it is out):
    late = {state.step for state in states
            if end_s - 1000.0 < state.step < end_s and state.active[KILLED_AUV]}
    assert late and late <= answered                     # (its AUV may have left W blind)


WAITING = 'import time; time.sleep(120)'
"""A stand-in node that would wait forever."""


def stand_in_nodes(started: list[runner_supervision.NodeProcess],
                   script_of: Callable[[str, dict], str]) -> Callable[..., object]:
    """A start_node for the runner that starts `python -c script_of(name, parameters)` in each
    node's place and appends it to started."""
    def stand_in(name: str, executable: str, parameters: dict, *, log_dir: Path,
                 keep_fds: tuple[int, ...], namespace: str = '') -> runner_supervision.NodeProcess:
        command = [sys.executable, '-c', script_of(name, parameters)]
        log_path = log_dir / f'{name}.log'
        started.append(runner_supervision.NodeProcess(
            name=name, process=runner_supervision.launch(command, log_path, mode='w',
                                                         keep_fds=keep_fds),
            log_path=log_path, command=command))
        return started[-1]
    return stand_in


def test_a_recorder_that_fails_at_start_up_stops_the_mission_with_its_reason(tmp_path):
    """The user asked for a recorded run: the runner stops everything rather than step unrecorded
    (stand-in processes here: the recorder fails at once, the other nodes would wait forever)."""
    failing = "print('recorder: cannot create the bag'); raise SystemExit(1)"
    started: list[runner_supervision.NodeProcess] = []
    stand_in = stand_in_nodes(started, lambda name, _: failing if name == 'recorder' else WAITING)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(runner_mission, 'start_node', stand_in)
        errors = io.StringIO()
        patch.setattr(sys, 'stderr', errors)
        began = time.monotonic()
        code = runner_cli.main(['--hours', '0.1', '--out', str(tmp_path / 'run')])
    assert code == 1, errors.getvalue()
    assert ('recorder exited (1) before the first step: recorder: cannot create the bag'
            in errors.getvalue())
    assert time.monotonic() - began < 30.0
    assert {node.name for node in started} >= {'recorder', 'simulator'}
    assert all(node.process.poll() is not None for node in started)


def test_a_node_that_does_not_stop_writes_its_stacks_before_it_is_killed(tmp_path, capsys):
    """A node stuck at shutdown is killed after the grace period, and its log tells where."""
    stuck = ('import signal, time\n'
             'from pdf_planner.support.stack_dumps import enable_stack_dumps\n'
             'enable_stack_dumps()\n'
             'signal.signal(signal.SIGINT, signal.SIG_IGN)\n'
             'signal.signal(signal.SIGTERM, signal.SIG_IGN)\n'
             'def stuck_in_shutdown():\n'
             '    time.sleep(120)\n'
             'print("up", flush=True)\n'
             'stuck_in_shutdown()\n')
    log_path = tmp_path / 'stuck.log'
    command = [sys.executable, '-c', stuck]
    process = runner_supervision.launch(command, log_path, mode='w', keep_fds=())
    node = runner_supervision.NodeProcess(name='stuck', log_path=log_path, command=command,
                                          process=process)
    deadline = time.monotonic() + 30.0
    while 'up' not in log_path.read_text(encoding='utf-8') and time.monotonic() < deadline:
        time.sleep(0.05)
    runner_supervision.stop_nodes([node], grace_s=1.0)
    assert node.process.returncode == -signal.SIGKILL
    assert 'stuck did not stop in time: killed' in capsys.readouterr().out
    assert 'in stuck_in_shutdown' in log_path.read_text(encoding='utf-8')


def test_a_simulator_slow_to_exit_after_its_summary_is_stopped(tmp_path, capsys):
    """A thousand planner nodes take minutes to destroy: once the summary is written and the
    mission reported finished, the runner waits SIMULATOR_EXIT_S for the simulator, then stops
    it, and the run counts as done (stand-in processes)."""
    started: list[runner_supervision.NodeProcess] = []

    def script(name: str, parameters: dict) -> str:
        if name != 'simulator':
            return WAITING
        summary = {'completed': True, 'real_time_factor': 100.0, 'collision_count': 0}
        return ('import json, pathlib, time\n'
                f'pathlib.Path({str(parameters["summary_path"])!r}).write_text('
                f'{json.dumps(summary)!r})\n'
                f'pathlib.Path({str(parameters["progress_path"])!r}).write_text('
                '\'{"event": "started"}\\n{"event": "finished"}\\n\')\n'
                'time.sleep(120)\n')

    stand_in = stand_in_nodes(started, script)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(runner_mission, 'start_node', stand_in)
        patch.setattr(runner_mission, 'SIMULATOR_EXIT_S', 1.0)
        began = time.monotonic()
        code = runner_cli.main(['--hours', '0.1', '--no-record', '--out', str(tmp_path / 'run')])
    output = capsys.readouterr().out
    assert code == 0, output
    assert 'still exiting 1 s after its summary' in output and '[mission] done in' in output
    assert time.monotonic() - began < 20.0
    assert all(node.process.poll() is not None for node in started)
    summary = json.loads((tmp_path / 'run' / 'summary.json').read_text(encoding='utf-8'))
    assert summary['completed'] and summary['total_wall_s'] < 20.0


def test_an_exit_is_reported_only_for_a_node_not_told_to_stop(tmp_path, capsys):
    """The recorder stops once the mission has finished, while the simulator may still be
    exiting: that is no lost recording. One that dies unasked is reported, once."""
    command = [sys.executable, '-c', 'pass']
    nodes = []
    for name in ('recorder', 'current_field'):
        log_path = tmp_path / f'{name}.log'
        nodes.append(runner_supervision.NodeProcess(
            name=name, log_path=log_path, command=command,
            process=runner_supervision.launch(command, log_path, mode='w', keep_fds=())))
    nodes[0].stop_requested = True              # as the runner asks it once 'finished' came
    for node in nodes:
        node.process.wait()
    reported: set[int] = set()
    runner_supervision.report_exits(nodes, reported)
    runner_supervision.report_exits(nodes, reported)
    out = capsys.readouterr().out
    assert 'recorder exited' not in out
    assert out.count('current_field exited (0): planners fall back') == 1
