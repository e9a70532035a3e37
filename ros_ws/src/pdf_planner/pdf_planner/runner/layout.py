"""Which processes a run starts: one planner per AUV, or groups of planners per process."""
from __future__ import annotations

import argparse
import math
import os


AUTO_SINGLE_MAX = 16
"""--planners-per-process auto: fleets up to this size get one planner process per AUV."""

AUTO_PROCESSES_PER_CORE = 2
"""--planners-per-process auto, larger fleets: planner processes per core (each holds numpy,
scipy, numba and rclpy, and wakes once per step)."""


def group_size_argument(text: str) -> int | str:
    """--planners-per-process: 'auto' or an integer >= 1."""
    if text == 'auto':
        return text
    try:
        size = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1 or 'auto', got {text!r}")
    if size < 1:
        raise argparse.ArgumentTypeError(f'must be >= 1, got {size}')
    return size


def group_size(requested: int | str, auv_count: int, cores: int | None) -> int:
    """Planners per process: requested, or for 'auto' one each up to AUTO_SINGLE_MAX AUVs and
    otherwise as many as spread the fleet over AUTO_PROCESSES_PER_CORE processes per core."""
    if requested != 'auto':
        return int(requested)
    if auv_count <= AUTO_SINGLE_MAX:
        return 1
    return math.ceil(auv_count / (AUTO_PROCESSES_PER_CORE * max(1, cores or 1)))


def planner_processes(arguments: argparse.Namespace,
                      auv_count: int) -> list[tuple[str, list[int]]]:
    """The planner processes to start, each (name, AUV ids): one `planner` per AUV, or
    planner_group processes of --planners-per-process AUVs; none with --external-planners."""
    if arguments.external_planners:
        return []
    size = group_size(arguments.planners_per_process, auv_count, os.cpu_count())
    if size == 1:
        return [(f'planner_{auv_id}', [auv_id]) for auv_id in range(auv_count)]
    groups = [list(range(first, min(first + size, auv_count)))
              for first in range(0, auv_count, size)]
    return [(f'planners_{ids[0]}-{ids[-1]}', ids) for ids in groups]


def fleet_readers(arguments: argparse.Namespace, auv_count: int) -> int:
    """Subscribers of /fleet_state the simulator waits for before step 0: one per planner
    process (external planners: one per AUV), the recorder and the visualizer in its process."""
    planners = (auv_count if arguments.external_planners
                else len(planner_processes(arguments, auv_count)))
    return planners + (0 if arguments.no_record else 2)


def node_names(arguments: argparse.Namespace, auv_count: int) -> list[str]:
    """The names (and log files) of the nodes the runner starts for this run."""
    names = [] if arguments.no_record else ['recorder']
    return names + ['current_field', 'mixture_optimizer', 'simulator'] + [
        name for name, _ in planner_processes(arguments, auv_count)]
