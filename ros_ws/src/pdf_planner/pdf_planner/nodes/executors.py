"""How the node programs run: one main() for all, on rclpy's C++ EventsExecutor where it pays."""
from __future__ import annotations

import sys
from typing import Callable, Sequence

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from pdf_planner.core.scenario import ScenarioError
from pdf_planner.stack_dumps import enable_stack_dumps

POLL_PERIOD_S = 0.1
"""Longest wait inside the executor, so that Python sees signals and `until` at this rate."""


def fast_executor() -> Executor:
    """An EventsExecutor: callbacks dispatched from C++ without rebuilding a Python wait set.

    Measured here: a pub/sub round trip between two nodes in one process takes about 135 us
    with it against 610 us with the SingleThreadedExecutor, and the mission's lockstep is a
    chain of such round trips (benchmarks/bench_lockstep.py: 3x more steps per second). It
    holds the GIL while it waits, so a node with a busy Python worker thread (the mixture
    optimizer while it optimizes) spins on the stock executor until the thread is done.
    Experimental in Jazzy; the node tests spin the nodes on the stock executors, so both paths
    are exercised.
    """
    return EventsExecutor()


def spin_fast(*nodes: Node, until: Callable[[], bool] = lambda: False,
              stock_while: Callable[[], bool] = lambda: False) -> None:
    """Spin nodes until shutdown or until(): on the stock executor while stock_while() holds,
    then on fast_executor.

    Raises KeyboardInterrupt / ExternalShutdownException like rclpy.spin, for main() to catch.
    """
    if stock_while():
        _spin(SingleThreadedExecutor(), nodes, lambda: not until() and stock_while())
    if rclpy.ok() and not until():
        _spin(fast_executor(), nodes, lambda: not until())


def _spin(executor: Executor, nodes: Sequence[Node], keep_on: Callable[[], bool]) -> None:
    """Spin nodes on executor while the context is up and keep_on() holds; then release them."""
    for node in nodes:
        executor.add_node(node)
    try:
        while rclpy.ok() and keep_on():
            executor.spin_once(timeout_sec=POLL_PERIOD_S)
    finally:
        for node in nodes:
            executor.remove_node(node)
        executor.shutdown()


def run_nodes(program: str, make_nodes: Callable[[], Sequence[Node]], *,
              args: list[str] | None = None,
              stock_while: Callable[[], bool] = lambda: False,
              until: Callable[[], bool] = lambda: False,
              on_interrupt: Callable[[], None] = lambda: None) -> None:
    """The main() of a node program: init, build the nodes, spin, always clean up.

    A ScenarioError while building (a bad scenario or parameter) exits 1 with its reason;
    Ctrl-C or an external shutdown before until() holds calls on_interrupt(), then exits normally.
    So does an error raised after the context went down: rclpy's signal handler shuts the
    context down from its own thread, so a callback busy at Ctrl-C can fail in its next rclpy
    call (a publish on an invalid context) before the KeyboardInterrupt is delivered.
    stock_while is spin_fast's.
    """
    enable_stack_dumps()
    rclpy.init(args=args)
    nodes: list[Node] = []
    failure = ''
    try:
        nodes = list(make_nodes())
        spin_fast(*nodes, until=until, stock_while=stock_while)
        if not until():
            on_interrupt()          # the context was shut down: rclpy handled the SIGINT
    except ScenarioError as error:
        failure = f'{program}: bad input: {error}'
    except (KeyboardInterrupt, ExternalShutdownException):
        on_interrupt()
    except Exception:
        if rclpy.ok():
            raise
        on_interrupt()
    finally:
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    if failure:
        print(failure, file=sys.stderr)
        sys.exit(1)
