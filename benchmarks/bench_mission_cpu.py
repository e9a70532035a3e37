"""Where a mission's time goes: CPU milliseconds per simulated step of every node process.

Runs scripts/run_mission.sh (default: the paper's scenario for 1 simulated hour), reads every
node's CPU time from /proc at each progress line, and divides the CPU used between the second
line and the first one a window later by the steps simulated in between. Prints one line per
process and the total (with the cores it kept busy). Usage: python
benchmarks/bench_mission_cpu.py [--hours 1] [--window 15] [runner options, e.g.
--planners-per-process 6]
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

PROGRESS = re.compile(r't_sim=(\d+)/\d+ s wall=([\d.]+)')
ROOT = Path(__file__).resolve().parent.parent


def node_cpu_s(out: Path) -> dict[str, float]:
    """CPU seconds (user + system) of each node process of the run writing to out."""
    tick = os.sysconf('SC_CLK_TCK')
    found: dict[str, float] = {}
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / 'cmdline').read_bytes().decode(errors='replace').split('\0')
            fields = (entry / 'stat').read_text().rsplit(')', 1)[1].split()
        except OSError:
            continue
        program = next((part for part in argv if '/lib/pdf_planner/' in part), None)
        if program is None or not any(str(out) in part for part in argv):
            continue
        name = Path(program).name + ''.join(
            part.split('=', 1)[1] for part in argv if part.startswith(('auv_id:=', 'auv_ids:=')))
        found[name] = (int(fields[11]) + int(fields[12])) / tick
    return found


def main() -> None:
    """Run the mission, measure one window between two progress lines, print the table."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--hours', type=float, default=1.0)
    parser.add_argument('--window', type=float, default=15.0,
                        help='wall seconds measured (progress lines come every 5 s)')
    arguments, runner_options = parser.parse_known_args()
    out = Path(tempfile.mkdtemp(prefix='bench_mission_cpu_'))
    runner = subprocess.Popen(
        [str(ROOT / 'scripts' / 'run_mission.sh'), '--hours', f'{arguments.hours:g}', '--out',
         str(out), *runner_options], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert runner.stdout is not None
    marks: list[tuple[int, float, dict[str, float]]] = []   # step, wall, CPU at each line
    for line in runner.stdout:
        match = PROGRESS.search(line)
        if match:
            marks.append((int(match.group(1)), float(match.group(2)), node_cpu_s(out)))
    runner.wait()
    first = marks[1] if len(marks) > 2 else None       # the first line may include start-up
    last = next((mark for mark in marks[2:] if first and mark[1] - first[1] >= arguments.window),
                None)
    if first is None or last is None or last[0] <= first[0]:
        sys.exit('the mission ended before the window did: give more --hours')
    steps, wall = last[0] - first[0], last[1] - first[1]
    print(f'{steps} steps in {wall:.1f} s of wall time: {steps / wall:.0f} steps/s')
    total = 0.0
    for name in sorted(last[2]):
        used = last[2][name] - first[2].get(name, last[2][name])
        total += used
        print(f'  {name:36s} {1e3 * used / steps:6.3f} ms CPU per step')
    print(f'  {"all processes":36s} {1e3 * total / steps:6.3f} ms CPU per step '
          f'({total / wall:.2f} cores busy)')


if __name__ == '__main__':
    main()
