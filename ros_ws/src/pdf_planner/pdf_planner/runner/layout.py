"""Which processes a run starts: the planners in the simulator's process, one planner process
per AUV, or groups of planners per process."""
from __future__ import annotations

import argparse

WITH_SIMULATOR = 'simulator'
"""--planners-per-process simulator: every planner in the simulator's process (each still its
own node with its own parameters and command topic), stepped by direct hand-off instead of a
DDS round trip per AUV."""


def group_size_argument(text: str) -> int | str:
    """--planners-per-process: 'auto', 'simulator' or an integer >= 1."""
    if text in ('auto', WITH_SIMULATOR):
        return text
    try:
        size = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected an integer >= 1, 'auto' or '{WITH_SIMULATOR}', got {text!r}")
    if size < 1:
        raise argparse.ArgumentTypeError(f'must be >= 1, got {size}')
    return size


def group_size(requested: int | str) -> int | str:
    """Planners per planner process, or WITH_SIMULATOR: 'auto' is WITH_SIMULATOR."""
    return WITH_SIMULATOR if requested == 'auto' else requested


def hosted_planners(arguments: argparse.Namespace, auv_count: int) -> list[int]:
    """The AUVs whose planners run in the simulator's process (none with --external-planners)."""
    if arguments.external_planners or group_size(arguments.planners_per_process) != WITH_SIMULATOR:
        return []
    return list(range(auv_count))


def planner_processes(arguments: argparse.Namespace,
                      auv_count: int) -> list[tuple[str, list[int]]]:
    """The planner processes to start, each (name, AUV ids): one `planner` per AUV, or
    planner_group processes of --planners-per-process AUVs; none with --external-planners or
    with the planners in the simulator's process."""
    size = group_size(arguments.planners_per_process)
    if arguments.external_planners or size == WITH_SIMULATOR:
        return []
    if size == 1:
        return [(f'planner_{auv_id}', [auv_id]) for auv_id in range(auv_count)]
    groups = [list(range(first, min(first + size, auv_count)))
              for first in range(0, auv_count, size)]
    return [(f'planners_{ids[0]}-{ids[-1]}', ids) for ids in groups]


def fleet_readers(arguments: argparse.Namespace, auv_count: int) -> int:
    """Subscribers of /fleet_state the simulator waits for before step 0: one per planner
    process (external planners: one per AUV). The recorder takes the fleet states from the
    step feed, which the simulator waits for too (the visualizer in its process draws what it
    records)."""
    return (auv_count if arguments.external_planners
            else len(planner_processes(arguments, auv_count)))


def node_names(arguments: argparse.Namespace, auv_count: int) -> list[str]:
    """The names (and log files) of the node processes the runner starts for this run."""
    names = [] if arguments.no_record else ['recorder']
    return names + ['current_field', 'mixture_optimizer', 'simulator'] + [
        name for name, _ in planner_processes(arguments, auv_count)]
