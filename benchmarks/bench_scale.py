"""Closed-loop scale: the whole ROS system for n = 12 ... 200 AUVs beside its in-process floor.

For each n, the paper's scenario with `fleet.count = n` deployed on the grid rule runs through
the mission runner (the planners where --planners-per-process puts them, by default in the
simulator's process; recording on unless --no-record), while the resident memory of all its node
processes is sampled. The same scenario's closed loop also runs in one process
(benchmarks/bench_mission_floor.py), once before the mission and once after, so that the
machine's drift over the pair cancels as far as it is steady. Prints, per n: wall ms per
simulated step, real-time factor, start-up, peak resident memory, stale planners, whether the
bag is complete, the floor's ms per step (the mean of the two runs) and the ratio of the two;
and draws them against n into a PNG.
The current model is trained once (cached under XDG_CACHE_HOME, kept between runs here).
Usage: python benchmarks/bench_scale.py [--auvs 12 50 100 200] [--seconds 300]
       [--planners-per-process auto] [--no-record] [--no-floor] [--png FILE]
"""
from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.exceptions import McapError

from pdf_planner.bag import iter_raw_messages
from pdf_planner.core.scenario import default_scenario_path
from pdf_planner.nodes import topics

ROOT = Path(__file__).resolve().parent.parent
STARTUP = re.compile(r'stepping after ([\d.]+) s of start-up')
FLOOR = re.compile(r'closed loop +[\d.]+ s +\((\d+) us/step')
SAMPLE_PERIOD_S = 0.5


@dataclass
class ScaleRun:
    """What one n measured."""

    count: int
    processes: int
    step_ms: float
    real_time_factor: float
    startup_s: float
    peak_rss_mb: float
    stale: int
    bag_complete: bool | None          # None: not recorded
    floor_step_ms: float | None


def write_scenario(directory: Path, count: int, seconds: float) -> Path:
    """The paper's scenario with count AUVs on the grid, seconds long, a coarse P_t grid."""
    raw = yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))
    raw['name'] = f'scale_{count}'
    raw['time']['end_s'] = raw['time']['start_s'] + seconds
    raw['fleet']['count'] = count
    if count != len(raw['fleet']['initial_positions_m']):
        raw['fleet']['initial_positions'] = 'grid'
    raw['track_detection']['grid_cells'] = [32, 32]
    path = directory / f'scale_{count}.yaml'
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding='utf-8')
    return path


def node_rss_mb(out: Path) -> tuple[float, int]:
    """Total resident memory [MB] of the node processes whose command line names out, and
    how many there are."""
    total_kb, processes = 0, 0
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / 'cmdline').read_bytes().decode(errors='replace')
            if '/lib/pdf_planner/' not in argv or str(out) not in argv:
                continue
            status = (entry / 'status').read_text()
        except OSError:
            continue
        match = re.search(r'VmRSS:\s+(\d+) kB', status)
        if match:
            total_kb += int(match.group(1))
            processes += 1
    return total_kb / 1024.0, processes


def run_mission(scenario: Path, out: Path, *, per_process: str, record: bool,
                environment: dict[str, str]) -> tuple[dict, float, float, int]:
    """One mission through the runner: its summary.json, start-up seconds, peak resident
    memory [MB] of its nodes and the most node processes seen at once."""
    command = [sys.executable, '-m', 'pdf_planner.runner', '--scenario', str(scenario),
               '--out', str(out), '--planners-per-process', per_process,
               '--step-deadline', '30']
    if not record:
        command.append('--no-record')
    runner = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              text=True, env=environment)
    peak = [0.0, 0]
    done = threading.Event()

    def sample() -> None:
        while not done.wait(SAMPLE_PERIOD_S):
            rss, processes = node_rss_mb(out)
            peak[0], peak[1] = max(peak[0], rss), max(peak[1], processes)

    sampler = threading.Thread(target=sample, daemon=True)
    sampler.start()
    assert runner.stdout is not None
    lines = []
    for line in runner.stdout:
        lines.append(line)
    done.set()
    sampler.join()
    if runner.wait() != 0:
        raise RuntimeError(f'mission failed ({runner.returncode}):\n{"".join(lines[-40:])}')
    startup = next((float(match.group(1)) for line in lines
                    if (match := STARTUP.search(line))), float('nan'))
    summary = json.loads((out / 'summary.json').read_text(encoding='utf-8'))
    return summary, startup, peak[0], peak[1]


def bag_complete(bag: Path, steps: int) -> bool:
    """Whether the bag opens and holds every step's fleet state, 0 to steps (the last, which no
    command follows, included)."""
    try:
        fleet_states = sum(1 for _ in iter_raw_messages(bag, [topics.FLEET_STATE]))
    except (OSError, ValueError, McapError):
        return False
    return fleet_states >= steps + 1


def floor_step_ms(scenario: Path) -> float:
    """ms per step of the same closed loop in one process (bench_mission_floor.py), one run."""
    result = subprocess.run([sys.executable, str(ROOT / 'benchmarks' / 'bench_mission_floor.py'),
                             '--scenario', str(scenario)], capture_output=True, text=True,
                            check=True)
    match = FLOOR.search(result.stdout)
    if match is None:
        raise RuntimeError(f'no closed-loop line in:\n{result.stdout}')
    return int(match.group(1)) / 1000.0


def draw(runs: list[ScaleRun], path: Path, title: str) -> None:
    """ms per step (system and floor), real-time factor, start-up and memory against n."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    counts = [run.count for run in runs]
    figure, axes = plt.subplots(1, 4, figsize=(15, 3.6))
    axes[0].plot(counts, [run.step_ms for run in runs], 'o-', label='ROS system')
    if all(run.floor_step_ms is not None for run in runs):
        axes[0].plot(counts, [run.floor_step_ms for run in runs], 's--', label='in-process floor')
    axes[0].set_ylabel('wall ms per simulated step')
    axes[0].legend()
    axes[1].plot(counts, [run.real_time_factor for run in runs], 'o-')
    axes[1].set_ylabel('real-time factor')
    axes[2].plot(counts, [run.startup_s for run in runs], 'o-')
    axes[2].set_ylabel('start-up [s]')
    axes[3].plot(counts, [run.peak_rss_mb / 1024.0 for run in runs], 'o-')
    axes[3].set_ylabel('resident memory, all nodes [GB]')
    for axis in axes:
        axis.set_xlabel('AUVs n')
        axis.grid(alpha=0.3)
        axis.set_ylim(bottom=0)
    figure.suptitle(title, fontsize=10)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)


def main() -> None:
    """Print the table and draw the PNG."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--auvs', type=int, nargs='+', default=[12, 50, 100, 200])
    parser.add_argument('--seconds', type=float, default=300.0, help='simulated seconds')
    parser.add_argument('--planners-per-process', default='auto', help="the runner's option")
    parser.add_argument('--no-record', action='store_true', help='run without a bag')
    parser.add_argument('--no-floor', action='store_true', help='skip the in-process floor')
    parser.add_argument('--png', type=Path, default=ROOT / 'docs' / 'performance' / 'scale.png')
    arguments = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix='bench_scale_'))
    environment = {**os.environ,
                   'XDG_CACHE_HOME': os.environ.get('XDG_CACHE_HOME', str(work / 'cache'))}
    record = not arguments.no_record
    heading = (f'{arguments.seconds:g} simulated s per mission, planners per process '
               f'{arguments.planners_per_process}, {"recorded" if record else "not recorded"}, '
               f'{os.cpu_count()} cores')
    print(heading, flush=True)
    print(f'{"n":>5} {"procs":>5} {"ms/step":>8} {"rtf":>7} {"startup s":>9} {"RSS GB":>7} '
          f'{"stale":>5} {"bag":>4} {"floor ms":>8} {"system/floor":>12}', flush=True)
    runs = []
    for count in arguments.auvs:
        scenario = write_scenario(work, count, arguments.seconds)
        began = time.monotonic()
        floor_before = None if arguments.no_floor else floor_step_ms(scenario)
        summary, startup, rss, processes = run_mission(
            scenario, work / f'run_{count}', per_process=arguments.planners_per_process,
            record=record, environment=environment)
        step_s = float(yaml.safe_load(scenario.read_text())['time']['step_s'])
        steps = round(summary['simulated_s'] / step_s)
        run = ScaleRun(
            count=count, processes=processes,
            step_ms=1e3 * summary['wall_s'] / steps,
            real_time_factor=summary['real_time_factor'], startup_s=startup, peak_rss_mb=rss,
            stale=len(summary['stale_planners_at_end']),
            bag_complete=bag_complete(Path(summary['bag']), steps) if record else None,
            floor_step_ms=None if floor_before is None else 0.5 * (
                floor_before + floor_step_ms(scenario)))
        runs.append(run)
        ratio = (f'{run.step_ms / run.floor_step_ms:12.1f}' if run.floor_step_ms else
                 f'{"-":>12}')
        floor = f'{run.floor_step_ms:8.2f}' if run.floor_step_ms else f'{"-":>8}'
        bag = {None: '-', True: 'yes', False: 'NO'}[run.bag_complete]
        print(f'{count:>5} {processes:>5} {run.step_ms:>8.2f} {run.real_time_factor:>7.1f} '
              f'{startup:>9.1f} {rss / 1024.0:>7.2f} {run.stale:>5} {bag:>4} {floor} {ratio}'
              f'   ({time.monotonic() - began:.0f} s)', flush=True)
    draw(runs, arguments.png, heading)
    print(f'procs: node processes at once; figure: {arguments.png}')


if __name__ == '__main__':
    main()
