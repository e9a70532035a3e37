"""How the node programs run: one main() for all, on rclpy's C++ EventsExecutor where it pays."""
from __future__ import annotations

import gc
import os
import signal
import sys
import threading
import time
from contextlib import contextmanager
from typing import Callable, Iterator, Sequence

import rclpy
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from pdf_planner.core.scenario import ScenarioError
from pdf_planner.runner.domains import RUNNER_PID
from pdf_planner.support.stack_dumps import enable_stack_dumps

POLL_PERIOD_S = 0.1
"""Longest wait inside the executor, so that Python sees signals and `until` at this rate."""


RUNNER_CHECK_PERIOD_S = 0.5
"""How often a node started by the mission runner looks whether the runner is still there [s]."""


def runner_gone(pid: int) -> bool:
    """Whether process pid (the mission runner) has exited."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    return False


def watch_runner(stopped: threading.Event) -> None:
    """Set stopped once the mission runner named by RUNNER_PID is gone (a thread of its own):
    a node it started must not outlive it, even behind a `ros2 run` that PR_SET_PDEATHSIG does
    not reach."""
    text = os.environ.get(RUNNER_PID, '')
    if not text.isdigit():
        return
    pid = int(text)

    def watch() -> None:
        while not stopped.wait(RUNNER_CHECK_PERIOD_S):
            if runner_gone(pid):
                print(f'mission runner (pid {pid}) gone: stopping', file=sys.stderr, flush=True)
                stopped.set()

    threading.Thread(target=watch, name='runner_watch', daemon=True).start()


@contextmanager
def stop_signals() -> Iterator[threading.Event]:
    """An event that SIGINT and SIGTERM set while the block runs (the handlers before are put
    back after it), and the end of the mission runner that started the node (watch_runner); on
    a thread other than the main one, where Python takes no signal, only the latter sets it."""
    stopped = threading.Event()
    watch_runner(stopped)
    if threading.current_thread() is not threading.main_thread():
        try:
            yield stopped
        finally:
            stopped.set()
        return
    previous = {signum: signal.signal(signum, lambda *_: stopped.set())
                for signum in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield stopped
    finally:
        stopped.set()               # ends the watch
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def freeze_startup_objects() -> None:
    """Leave every object alive now (the modules, the nodes) out of the garbage collector's
    passes.

    A node process holds a great many objects once started (numpy, scipy, numba, rclpy), and
    each full pass of the cyclic collector would visit them all, in the middle of a step;
    frozen, the passes visit only what the steps allocate.
    """
    gc.freeze()


def fast_executor() -> Executor:
    """An EventsExecutor: callbacks dispatched from C++ without rebuilding a Python wait set.

    The mission's lockstep is a chain of pub/sub round trips, each several times faster with
    it than with the SingleThreadedExecutor (benchmarks/bench_lockstep.py). It holds the GIL
    while it waits, so a node with a busy Python worker thread (the mixture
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


def spin_in_bursts(*nodes: Node, until: Callable[[], bool], period_s: float) -> None:
    """Spin nodes on fast_executor in bursts until shutdown or until(): sleep period_s, then
    run what arrived meanwhile (and what arrives) for period_s / 2.

    For a node off the lockstep's critical path (the recorder): a message no longer wakes its
    thread when it arrives, so a burst of them costs one wake-up. Callbacks run in arrival
    order, as with spin_fast, at most 1.5 period_s later.
    """
    executor = fast_executor()
    for node in nodes:
        executor.add_node(node)
    never = Future()
    try:
        while rclpy.ok() and not until():
            time.sleep(period_s)
            executor.spin_until_future_complete(never, timeout_sec=period_s / 2.0)
    finally:
        for node in nodes:
            executor.remove_node(node)
        executor.shutdown()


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
              on_interrupt: Callable[[], None] = lambda: None,
              run: Callable[[Sequence[Node], threading.Event], None] | None = None,
              exit_code: Callable[[], int] = lambda: 0) -> None:
    """The main() of every node program: init, build the nodes, run them, always clean up.

    Once the nodes are built, SIGINT and SIGTERM only set a flag the loop polls: rclpy's own
    handler shuts the context down from another thread and raises KeyboardInterrupt wherever
    the main thread is, also inside a callback that C++ called (a suspect in a planner process
    that never stopped after Ctrl-C). So the nodes stop, are destroyed and the context shuts
    down in order, on this thread.
    By default the nodes spin (spin_fast, stock_while is its) until until() holds or a stop
    signal; run(nodes, stopped) replaces that (the recorder drains its queues after the signal,
    the replay plays its bag). A ValueError while building the nodes (a bad scenario, parameter
    or bag) and a ScenarioError later exit 1 with the reason; a stop signal or an external
    shutdown before until() holds calls on_interrupt(), then exits with exit_code(). So does an
    error raised after the context went down (a callback's next rclpy call fails once someone
    else shut the context down).
    """
    enable_stack_dumps()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    nodes: list[Node] = []
    failure = ''
    try:
        try:
            nodes = list(make_nodes())  # Ctrl-C here (e.g. while training) interrupts at once
        except ValueError as error:
            raise ScenarioError(str(error)) from None
        freeze_startup_objects()
        with stop_signals() as stopped:
            if run is not None:
                run(nodes, stopped)
            else:
                spin_fast(*nodes, until=lambda: until() or stopped.is_set(),
                          stock_while=stock_while)
                if not until():
                    on_interrupt()      # stopped by a signal, or the context was shut down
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
    code = exit_code()
    if code:
        sys.exit(code)
