"""Stack dumps of a node process on request, for a node that hangs (no rclpy here: the mission
runner uses it too)."""
from __future__ import annotations

import faulthandler
import io
import signal
import sys

STACK_DUMP_SIGNAL = signal.SIGUSR1
"""`kill -USR1 PID` makes a node program write every thread's Python stack to stderr (its log)."""


def enable_stack_dumps() -> None:
    """Let STACK_DUMP_SIGNAL dump the stacks, even of a thread stuck in C holding the GIL: the
    mission runner asks for them before it kills a node that does not stop.

    They go to the process's own standard error (sys.__stderr__: a node called in-process under
    a test whose sys.stderr is captured still has it); without one there is nowhere to write.
    """
    stream = sys.__stderr__
    if stream is None:
        return
    try:
        faulthandler.register(STACK_DUMP_SIGNAL, file=stream, all_threads=True)
    except io.UnsupportedOperation:     # a standard error that is no file descriptor
        return
