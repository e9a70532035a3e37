"""The paper mission through the mission runner beside its in-process floor, in alternation.

Each round runs the mission through the runner, recorded, for each process layout asked for
(--planners-per-process values), and the floor (benchmarks/bench_mission_floor.py: the same
closed loop, core modules called in one process) before the first mission and after each: every
mission lies between two floors, and its stepping is set against their mean, so that the
machine's drift over a round (its speed here changed by up to 1.7x between runs) cancels as far
as it is steady. Prints per round and layout: the floors' closed loops before and after, the
mission's stepping (summary.json wall_s), its start-up (until the first step) and shutdown, the
whole command, stepping / floor, and the stepping's excess over the floor per simulated step
(what the lockstep itself costs, which a faster floor does not change, unlike the ratio); then
the energy (eq. 3) and when each node process logged first and each start-up milestone came.
The first mission of a fresh cache (--cold) trains the current model and optimizes the weights:
its start-up is printed apart.
Usage: python benchmarks/bench_mission_ratio.py [--hours H] [--rounds 2]
       [--layouts simulator 1] [--cold]
"""
from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pdf_planner.core.scenario import default_scenario_path, load_scenario

ROOT = Path(__file__).resolve().parent.parent
STARTUP = re.compile(r'stepping after ([\d.]+) s of start-up')
LOG_LINE = re.compile(r'\[\w+\] \[(\d+\.\d+)\] \[([\w.]+)\]: (.*)')
MILESTONES = {'current model': 'serving current model', 'goal PDF': 'mixture_optimizer]: loaded',
              'planners built': 'planners in this process', 'step 0': 'starting with'}
"""Start-up phases, as the first log line (of the run's logs) that contains the text."""
FLOOR = re.compile(r'closed loop +([\d.]+) s')
STEP_S = load_scenario(default_scenario_path()).time.step_s
"""The packaged scenario's step, which the runner and the floor both run."""


def floor_s(hours: float | None) -> float:
    """Seconds of the floor's closed loop."""
    command = [sys.executable, str(ROOT / 'benchmarks' / 'bench_mission_floor.py')]
    if hours is not None:
        command += ['--hours', f'{hours:g}']
    result = subprocess.run(command, capture_output=True, text=True, check=True)
    match = FLOOR.search(result.stdout)
    if match is None:
        raise RuntimeError(f'no closed-loop line in:\n{result.stdout}')
    return float(match.group(1))


def mission(out: Path, hours: float | None, layout: str,
            environment: dict[str, str]) -> dict[str, object]:
    """One recorded mission through the runner: stepping, start-up, shutdown, whole command [s],
    simulated steps, stale planners, energy and the start-up phases."""
    command = [sys.executable, '-m', 'pdf_planner.runner', '--out', str(out),
               '--planners-per-process', layout]
    if hours is not None:
        command += ['--hours', f'{hours:g}']
    began = time.monotonic()
    began_wall_s = time.time()
    result = subprocess.run(command, capture_output=True, text=True, env=environment)
    whole_s = time.monotonic() - began
    if result.returncode != 0:
        raise RuntimeError(f'mission failed ({result.returncode}):\n{result.stdout[-3000:]}')
    match = STARTUP.search(result.stdout)
    startup_s = float(match.group(1)) if match else float('nan')
    summary = json.loads((out / 'summary.json').read_text(encoding='utf-8'))
    stepping_s = float(summary['wall_s'])
    return {'stepping': stepping_s, 'startup': startup_s,
            'shutdown': whole_s - startup_s - stepping_s, 'whole': whole_s,
            'steps': round(float(summary['simulated_s']) / STEP_S),
            'stale': len(summary['stale_planners_at_end']), 'energy': summary['energy_total'],
            'phases': startup_phases(out / 'logs', began_wall_s)}


def startup_phases(logs: Path, began_s: float) -> str:
    """When each node process logged first, and the start-up milestones, in seconds after the
    command began (wall clock, as the nodes' log stamps)."""
    first: dict[str, float] = {}
    milestones: dict[str, float] = {}
    for path in sorted(logs.glob('*.log')):
        for line in path.read_text(encoding='utf-8', errors='replace').splitlines():
            match = LOG_LINE.match(line)
            if match is None:
                continue
            at_s = float(match.group(1)) - began_s
            first.setdefault(path.stem, at_s)
            for name, text in MILESTONES.items():
                if text in f'{match.group(2)}]: {match.group(3)}':
                    milestones[name] = min(milestones.get(name, at_s), at_s)
    ordered = sorted(first.items(), key=lambda item: item[1])
    nodes = ', '.join(f'{name} {at_s:.1f}' for name, at_s in ordered)
    marks = ', '.join(f'{name} {milestones[name]:.1f}' for name in MILESTONES
                      if name in milestones)
    return f'first log line [s]: {nodes}; then {marks}'


def main() -> None:
    """Alternate the floor and the missions; print each round and the medians."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--hours', type=float, default=None,
                        help="simulated hours (default: the scenario's 9)")
    parser.add_argument('--rounds', type=int, default=2)
    parser.add_argument('--layouts', nargs='+', default=['simulator'],
                        help='--planners-per-process values to run, e.g. simulator 1')
    parser.add_argument('--cold', action='store_true',
                        help='start from an empty cache: the first mission trains and optimizes')
    arguments = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix='bench_mission_ratio_'))
    environment = dict(os.environ)
    if arguments.cold:
        environment['XDG_CACHE_HOME'] = str(work / 'cache')
    print(f'{os.cpu_count()} cores, {arguments.hours or "scenario"} h, layouts '
          f'{arguments.layouts}, {arguments.rounds} rounds', flush=True)
    print(f'{"round":>5} {"layout":>9} {"floors s":>12} {"stepping s":>10} {"ratio":>6} '
          f'{"start-up s":>10} {"shutdown s":>10} {"whole s":>8} {"stale":>5} '
          f'{"over floor us/step":>18}', flush=True)
    ratios: dict[str, list[float]] = {layout: [] for layout in arguments.layouts}
    excesses: dict[str, list[float]] = {layout: [] for layout in arguments.layouts}
    floor_before = floor_s(arguments.hours)
    for round_index in range(arguments.rounds):
        for layout in arguments.layouts:
            run = mission(work / f'run_{round_index}_{layout}', arguments.hours, layout,
                          environment)
            floor_after = floor_s(arguments.hours)
            floor = 0.5 * (floor_before + floor_after)
            ratio = run['stepping'] / floor
            excess_us = 1e6 * (run['stepping'] - floor) / run['steps']
            ratios[layout].append(ratio)
            excesses[layout].append(excess_us)
            cold = ' (cold: trained and optimized)' if arguments.cold and not (
                round_index or layout != arguments.layouts[0]) else ''
            floors = f'{floor_before:.2f}, {floor_after:.2f}'
            print(f'{round_index:>5} {layout:>9} {floors:>12} {run["stepping"]:>10.1f} '
                  f'{ratio:>6.2f} {run["startup"]:>10.1f} {run["shutdown"]:>10.1f} '
                  f'{run["whole"]:>8.1f} {run["stale"]:>5} {excess_us:>18.0f}{cold}',
                  flush=True)
            floor_before = floor_after
            print(f'      energy {run["energy"]!r} m^2/s; start-up {run["phases"]}', flush=True)
    for layout, values in ratios.items():
        quartiles = statistics.quantiles(values, n=4) if len(values) > 1 else values * 3
        print(f'stepping / floor, layout {layout}: median {statistics.median(values):.2f} '
              f'(quartiles {quartiles[0]:.2f} and {quartiles[2]:.2f}; '
              f'{sum(value > 2.0 for value in values)} of {len(values)} rounds above 2.0); '
              f'over the floor {statistics.median(excesses[layout]):.0f} us a step')


if __name__ == '__main__':
    main()
