"""How the node programs run: one main() for all, on rclpy's C++ EventsExecutor where it pays."""
from __future__ import annotations

import sys
from typing import Callable, Sequence

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from pdf_planner.core.scenario import ScenarioError

POLL_PERIOD_S = 0.1
"""Longest wait inside the executor, so that Python sees signals and `until` at this rate."""


def fast_executor() -> Executor:
    """An EventsExecutor: callbacks dispatched from C++ without rebuilding a Python wait set.

    Measured here: a pub/sub round trip between two nodes in one process takes about 135 us
    with it against 610 us with the SingleThreadedExecutor, and the mission's lockstep is a
    chain of such round trips (benchmarks/bench_lockstep.py: 3x more steps per second). It
    holds the GIL while it waits, so a node with a Python worker thread (the mixture optimizer)
    keeps the stock executor. Experimental in Jazzy; the node tests spin the nodes on the stock
    executors, so both paths are exercised.
    """
    return EventsExecutor()


def spin_fast(*nodes: Node, until: Callable[[], bool] = lambda: False,
              fast: bool = True) -> None:
    """Spin nodes on one executor (fast_executor unless fast is false) until shutdown or until().

    Raises KeyboardInterrupt / ExternalShutdownException like rclpy.spin, for main() to catch.
    """
    executor = fast_executor() if fast else SingleThreadedExecutor()
    for node in nodes:
        executor.add_node(node)
    try:
        while rclpy.ok() and not until():
            executor.spin_once(timeout_sec=POLL_PERIOD_S)
    finally:
        executor.shutdown()


def run_nodes(program: str, make_nodes: Callable[[], Sequence[Node]], *,
              args: list[str] | None = None, fast: bool = True,
              until: Callable[[], bool] = lambda: False,
              on_interrupt: Callable[[], None] = lambda: None) -> None:
    """The main() of a node program: init, build the nodes, spin, always clean up.

    A ScenarioError while building (a bad scenario or parameter) exits 1 with its reason;
    Ctrl-C or an external shutdown before until() holds calls on_interrupt(), then exits normally.
    """
    rclpy.init(args=args)
    nodes: list[Node] = []
    failure = ''
    try:
        nodes = list(make_nodes())
        spin_fast(*nodes, until=until, fast=fast)
        if not until():
            on_interrupt()          # the context was shut down: rclpy handled the SIGINT
    except ScenarioError as error:
        failure = f'{program}: bad input: {error}'
    except (KeyboardInterrupt, ExternalShutdownException):
        on_interrupt()
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    if failure:
        print(failure, file=sys.stderr)
        sys.exit(1)
