"""Helpers for in-process rclpy tests: a fresh context per test and spinning until a condition."""
from __future__ import annotations

import contextlib
import time
from typing import Callable, Iterator

import rclpy
from rclpy.context import Context
from rclpy.executors import Executor, SingleThreadedExecutor


@contextlib.contextmanager
def ros_context() -> Iterator[Context]:
    """Yield an initialized rclpy Context of its own, shut down afterwards."""
    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


@contextlib.contextmanager
def spinning(context: Context, *nodes) -> Iterator[Executor]:
    """Yield a SingleThreadedExecutor holding nodes; destroy the nodes and the executor after."""
    executor = SingleThreadedExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    try:
        yield executor
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()


def spin_until(executor: Executor, predicate: Callable[[], bool], timeout_s: float = 10.0) -> bool:
    """Spin executor until predicate() is true or timeout_s passes; return predicate()."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        remaining = deadline - time.monotonic()
        if remaining <= 0.0:
            return predicate()
        executor.spin_once(timeout_sec=min(0.05, remaining))
    return True
