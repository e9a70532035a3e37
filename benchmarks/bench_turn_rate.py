"""How hard the fleet of a recorded mission turns: turn rates and command flips from its bag.

Reads every /fleet_state (headings) and /auv_<id>/heading_command (the course commanded for
that step, and whether the local-minimum escape made it) of a run directory's bag and prints,
over its last --window-h hours (default 2, the report's "on station" window), the statistics of
pdf_planner.core.metrics.turn_statistics: the fleet's mean turn rate |heading change| / t_s, the
share of steps turning faster than --fast-deg-s (10), the largest change of a commanded course
between two steps and the share of steps whose command changes by more than 90 deg (and how
many of those the escape made), and each AUV's mean turn rate; then the eq.-3 energy of the
window and of the whole run (R = I, as the report).
Usage: python benchmarks/bench_turn_rate.py RUN_DIR [RUN_DIR ...] [--window-h 2]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from pdf_planner.bag import bag_metadata, read_bag
from pdf_planner.core.evaluation.metrics import turn_statistics
from pdf_planner.msgs.time import seconds_of
from pdf_planner.nodes.topics import HEADING_COMMAND


def load_turns(run: Path, window_s: float) -> dict[str, np.ndarray]:
    """Times, headings, commands, escaping, active and energy of the steps in the last
    window_s of the run, by step and AUV id."""
    bag = run / 'bag'
    commands = sorted(topic for topic in bag_metadata(bag).topics
                      if topic.endswith('/' + HEADING_COMMAND))
    states: dict[int, tuple] = {}
    orders: dict[tuple[int, int], tuple[float, bool]] = {}
    for message in read_bag(bag, ['/fleet_state', *commands]):
        msg = message.message
        if message.topic == '/fleet_state':
            ids = np.asarray(msg.auv_id)
            order = np.argsort(ids, kind='stable')
            states[int(msg.step)] = (seconds_of(msg.stamp), np.asarray(msg.heading_rad)[order],
                                     np.asarray(msg.active, dtype=bool)[order],
                                     np.asarray(msg.energy)[order])
        else:
            orders[(int(msg.step), int(msg.auv_id))] = (msg.heading_rad, bool(msg.escaping))
    steps = sorted(states)
    end_s = states[steps[-1]][0]
    kept = [step for step in steps if states[step][0] >= end_s - window_s]
    count = len(states[kept[0]][1])
    command = np.full((len(kept), count), np.nan)
    escaping = np.zeros((len(kept), count), dtype=bool)
    for row, step in enumerate(kept):
        for auv in range(count):
            command[row, auv], escaping[row, auv] = orders.get((step, auv), (np.nan, False))
    has_command = np.isfinite(command)
    return {'times_s': np.array([states[step][0] for step in kept]),
            'headings_rad': np.array([states[step][1] for step in kept]),
            'commands_rad': np.where(has_command, command, 0.0), 'escaping': escaping,
            'active': np.array([states[step][2] for step in kept]) & has_command,
            'energy_window': states[kept[-1]][3].sum() - states[kept[0]][3].sum(),
            'energy_total': states[steps[-1]][3].sum() - states[steps[0]][3].sum()}


def main() -> None:
    """Print the turn statistics of each run."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('runs', type=Path, nargs='+')
    parser.add_argument('--window-h', type=float, default=2.0)
    parser.add_argument('--fast-deg-s', type=float, default=10.0)
    arguments = parser.parse_args()
    for run in arguments.runs:
        data = load_turns(run, arguments.window_h * 3600.0)
        stats = turn_statistics(data['times_s'], data['headings_rad'], data['commands_rad'],
                                data['escaping'], data['active'],
                                fast_deg_s=arguments.fast_deg_s)
        print(f'{run}: last {arguments.window_h:g} h, {len(data["times_s"])} steps')
        print(f'  fleet mean turn rate        {stats.mean_turn_rate_deg_s:8.2f} deg/s')
        print(f'  steps turning > {arguments.fast_deg_s:g} deg/s   '
              f'{100.0 * stats.fast_turn_fraction:8.1f} %')
        print(f'  largest command change      {stats.max_command_change_deg:8.1f} deg')
        print(f'  command changes > 90 deg    {100.0 * stats.command_flip_fraction:8.2f} % of '
              f'steps ({100.0 * stats.escaping_flip_fraction:.0f} % of them escaping)')
        print('  per AUV [deg/s]             '
              + ' '.join(f'{value:.1f}' for value in stats.per_auv_turn_rate_deg_s))
        print(f'  energy, window / run        {data["energy_window"] / 1e6:8.3f} / '
              f'{data["energy_total"] / 1e6:.3f} km^2/s')


if __name__ == '__main__':
    main()
