"""Closed-loop scale: per-step wall time of the whole ROS system for n = 12 ... 200 AUVs.

Generates the paper's scenario with n AUVs on a grid spread over W (clear of the C-obstacles),
runs short missions through the mission runner (every node a process, planners grouped with
--planners-per-process) and reads summary.json: wall seconds per simulated step, real-time
factor, stale planners. The mixture optimizer depends on n only through the binomial of P_t,
and the current model is trained once (cached under XDG_CACHE_HOME, kept between runs here).
Usage: python benchmarks/bench_scale.py [--auvs 12 50 100 200] [--seconds 60] [--processes 4]
       [--repeat 2] [--record]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml

from pdf_planner.core.geometry import validate_convex_polygon
from pdf_planner.core.scenario import default_scenario_path

CLEARANCE_M = 6000.0
"""Initial positions stay this far from obstacles and the boundary of W."""


def spread_positions(raw: dict, count: int) -> list[list[float]]:
    """count positions on a near-square grid over W, clear of every obstacle's box."""
    length_x, length_y = raw['roi']['length_x_m'], raw['roi']['length_y_m']
    boxes = [validate_convex_polygon(np.array(polygon, dtype=float), 'obstacle')
             for polygon in raw['obstacles']['polygons_m']]
    columns = max(1, math.ceil(math.sqrt(count * length_x / length_y)))
    while True:
        rows = math.ceil(count * 1.6 / columns)
        xs = np.linspace(CLEARANCE_M, length_x - CLEARANCE_M, columns)
        ys = np.linspace(CLEARANCE_M, length_y - CLEARANCE_M, rows)
        points = [[float(x), float(y)] for y in ys for x in xs
                  if all(not (box[:, 0].min() - CLEARANCE_M < x < box[:, 0].max() + CLEARANCE_M
                              and box[:, 1].min() - CLEARANCE_M < y < box[:, 1].max()
                              + CLEARANCE_M) for box in boxes)]
        if len(points) >= count:
            chosen = np.linspace(0, len(points) - 1, count).round().astype(int)
            return [points[index] for index in chosen]
        columns += 1


def write_scenario(directory: Path, count: int, seconds: float) -> Path:
    """The paper's scenario with count AUVs, seconds long, a coarse P_t grid; return its path."""
    raw = yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))
    raw['name'] = f'scale_{count}'
    raw['time']['end_s'] = raw['time']['start_s'] + seconds
    raw['fleet']['count'] = count
    raw['fleet']['initial_positions_m'] = spread_positions(raw, count)
    raw['track_detection']['grid_cells'] = [32, 32]
    path = directory / f'scale_{count}.yaml'
    path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding='utf-8')
    return path


def run_mission(scenario: Path, out: Path, *, per_process: int, record: bool,
                environment: dict[str, str]) -> dict:
    """One mission through the runner; its summary.json."""
    command = [sys.executable, '-m', 'pdf_planner.mission_runner', '--scenario', str(scenario),
               '--out', str(out), '--planners-per-process', str(per_process),
               '--step-deadline', '30']
    if not record:
        command.append('--no-record')
    result = subprocess.run(command, capture_output=True, text=True, env=environment)
    if result.returncode != 0:
        raise RuntimeError(f'mission failed ({result.returncode}):\n{result.stdout[-3000:]}')
    return json.loads((out / 'summary.json').read_text(encoding='utf-8'))


def main() -> None:
    """Print a table of per-step wall time against n."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--auvs', type=int, nargs='+', default=[12, 50, 100, 200])
    parser.add_argument('--seconds', type=float, default=60.0, help='simulated seconds')
    parser.add_argument('--processes', type=int, default=4,
                        help='planner processes (planners per process = ceil(n / this))')
    parser.add_argument('--repeat', type=int, default=2)
    parser.add_argument('--record', action='store_true', help='record a bag too')
    arguments = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix='bench_scale_'))
    environment = {**os.environ,
                   'XDG_CACHE_HOME': os.environ.get('XDG_CACHE_HOME', str(work / 'cache'))}
    print(f'{arguments.seconds:g} simulated s per mission, {arguments.processes} planner '
          f'processes, {"recorded" if arguments.record else "--no-record"}, '
          f'{os.cpu_count()} cores; best of {arguments.repeat}')
    print(f'{"n":>5} {"per proc":>8} {"ms/step":>9} {"ms/step/AUV":>11} {"growth":>7} '
          f'{"rtf":>7} {"stale":>5} {"startup s":>9}')
    baseline = None
    for count in arguments.auvs:
        scenario = write_scenario(work, count, arguments.seconds)
        per_process = max(1, math.ceil(count / arguments.processes))
        runs = [run_mission(scenario, work / f'run_{count}_{attempt}', per_process=per_process,
                            record=arguments.record, environment=environment)
                for attempt in range(arguments.repeat)]
        best = min(runs, key=lambda summary: summary['wall_s'])
        step_ms = 1e3 * best['wall_s'] / best['simulated_s'] * float(
            yaml.safe_load(scenario.read_text())['time']['step_s'])
        baseline = baseline or (count, step_ms)
        growth = step_ms / baseline[1]
        print(f'{count:>5} {per_process:>8} {step_ms:>9.1f} {step_ms / count:>11.2f} '
              f'{growth:>6.1f}x {best["real_time_factor"]:>7.1f} '
              f'{len(best["stale_planners_at_end"]):>5} '
              f'{best["total_wall_s"] - best["wall_s"]:>9.1f}', flush=True)
    print(f'growth: ms/step relative to n = {baseline[0]}; flat ms/step/AUV: linear growth')


if __name__ == '__main__':
    main()
