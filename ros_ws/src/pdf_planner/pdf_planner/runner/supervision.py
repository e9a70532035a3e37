"""The runner's node processes: how each is started (`ros2 run` or the installed program, in its
own session, dying with the runner), restarted, watched and stopped."""
from __future__ import annotations

import ctypes
import os
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

from pdf_planner.runner.domains import RUNNER_PID
from pdf_planner.runner.security import enclave_of
from pdf_planner.support.stack_dumps import STACK_DUMP_SIGNAL


STACK_DUMP_WAIT_S = 1.0
"""How long a node that does not stop gets to write its stacks before it is killed."""

POLL_PERIOD_S = 0.1
"""How often the runner looks at its nodes (progress, exits) [s]."""

PR_SET_PDEATHSIG = 1
"""prctl option: the signal a process gets when its parent dies (linux/prctl.h)."""

MAX_RESTARTS = 5
"""--restart-planners starts one planner at most this many times again (a crash loop stops)."""


@dataclass
class Stopping:
    """Whether the runner is stopping its nodes, and whether it was told again to hurry."""

    begun: bool = False
    hurry: bool = False


STOPPING = Stopping()
"""The runner's stop state, which the signal handler and stop_nodes share."""

ESCALATED_GRACE_S = 3.0
"""After a second Ctrl-C, nodes get at most this long more before SIGKILL [s]."""


@dataclass
class NodeProcess:
    """One started node: its name, process, log file and how to start it again."""

    name: str
    process: subprocess.Popen
    log_path: Path
    command: list[str]
    keep_fds: tuple[int, ...] = ()     # descriptors it holds (the domain claim's lock)
    restarts: int = 0
    abandoned: bool = False        # died once more after MAX_RESTARTS: left stopped
    stop_requested: bool = False   # sent SIGTERM once (a second one would cut its shutdown)

    def request_stop(self) -> None:
        """SIGTERM the node if it runs and was not sent one yet."""
        if not self.stop_requested and self.process.poll() is None:
            self.stop_requested = True
            self.process.terminate()

    def restart(self) -> None:
        """Start the node again with the same command line, appending to its log."""
        self.process = launch(self.command, self.log_path, mode='a', keep_fds=self.keep_fds)
        self.restarts += 1


def node_command(executable: str) -> list[str]:
    """How to start a pdf_planner node: `ros2 run` where it exists, else the installed program."""
    if shutil.which('ros2'):
        return ['ros2', 'run', 'pdf_planner', executable]
    prefix = os.environ.get('PDF_PLANNER_ROOT', str(Path.cwd()))
    program = Path(prefix) / 'ros_ws' / 'install' / 'pdf_planner' / 'lib' / 'pdf_planner'
    program = program / executable
    if not program.exists():
        raise FileNotFoundError(f'{program} not found: run scripts/setup.sh first')
    return [str(program)]


def start_node(name: str, executable: str, parameters: dict[str, object], *, log_dir: Path,
               keep_fds: tuple[int, ...], namespace: str = '') -> NodeProcess:
    """Start one node process with its parameters, its output going to log_dir/name.log, the
    descriptors keep_fds (the domain claim) open in it."""
    command = node_command(executable) + ['--ros-args']
    for key, value in parameters.items():
        command += ['-p', f'{key}:={value}']
    if namespace:
        command += ['-r', f'__ns:={namespace}']
    if os.environ.get('ROS_SECURITY_ENABLE') == 'true':
        command += ['--enclave', enclave_of(name)]
    log_path = log_dir / f'{name}.log'
    return NodeProcess(name=name, process=launch(command, log_path, mode='w', keep_fds=keep_fds),
                       log_path=log_path, command=command, keep_fds=keep_fds)


def launch(command: list[str], log_path: Path, *, mode: str,
           keep_fds: tuple[int, ...]) -> subprocess.Popen:
    """Start command in its own session, its output written (mode 'w') or appended to log_path.

    The node cannot outlive the runner: the kernel sends it SIGTERM when the runner dies, however
    (PR_SET_PDEATHSIG), and RUNNER_PID lets it (and a `ros2 run` child of it) see that the runner
    is gone (pdf_planner.nodes.executors). keep_fds stay open in it, so that it holds the domain
    claim until it exits.
    """
    with log_path.open(mode, encoding='utf-8') as log_file:
        return subprocess.Popen(command, stdout=log_file, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, start_new_session=True,
                                pass_fds=keep_fds, preexec_fn=die_with_parent,
                                env={**os.environ, RUNNER_PID: str(os.getpid())})


def die_with_parent() -> None:
    """In the child before exec: ask for SIGTERM when the parent (the runner) dies."""
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)


def stop_nodes(nodes: list[NodeProcess], *, grace_s: float = 15.0) -> None:
    """SIGTERM every node still running, then SIGKILL whatever is left after grace_s, once it
    has written its threads' stacks to its log (pdf_planner.support.stack_dumps) for a diagnosis.

    A running node stops on SIGTERM as on SIGINT (finishing its work: the recorder its bag),
    and one still starting (importing, training) ends at once, without the traceback a
    KeyboardInterrupt would leave in its log. Ctrl-C (or SIGTERM) again while they stop cuts
    the grace to ESCALATED_GRACE_S (see STOPPING).
    """
    for node in nodes:
        node.request_stop()
    deadline = time.monotonic() + grace_s
    while any(node.process.poll() is None for node in nodes):
        if STOPPING.hurry:
            deadline = min(deadline, time.monotonic() + ESCALATED_GRACE_S)
        if time.monotonic() >= deadline:
            break
        time.sleep(POLL_PERIOD_S)
    for node in nodes:
        if node.process.poll() is None:
            node.process.send_signal(STACK_DUMP_SIGNAL)
            time.sleep(STACK_DUMP_WAIT_S)
            node.process.kill()
            node.process.wait()
            print(f'[mission] {node.name} did not stop in time: killed; the stacks of its '
                  f'threads then are at the end of {node.log_path}', flush=True)


def restart_dead(planners: list[NodeProcess], *, running: bool) -> None:
    """Start again every planner process that died while the mission runs (MAX_RESTARTS)."""
    for node in planners:
        if not running or node.process.poll() is None or node.abandoned or node.stop_requested:
            continue
        code = node.process.returncode
        if node.restarts == MAX_RESTARTS:
            node.abandoned = True
            print(f'[mission] {node.name} exited ({code}) after {MAX_RESTARTS} restarts: left '
                  f'stopped, its AUV keeps its last command; log in {node.log_path}', flush=True)
            continue
        node.restart()
        print(f'[mission] {node.name} exited ({code}): restarted (restart {node.restarts}); '
              f'log in {node.log_path}', flush=True)


REPORTED_EXITS = {
    'recorder': 'the rest of the run is not recorded',
    'current_field': 'planners fall back to their cached current windows',
    'mixture_optimizer': 'planners keep the PDF snapshots they have'}
"""Nodes whose exit once stepping has begun the mission outlives, and what it then lacks
(before the first step such an exit stops the mission: startup_failure)."""


def startup_failure(nodes: list[NodeProcess]) -> str:
    """Why the mission cannot start as asked ('' if it can): a recorder, current field or
    optimizer that exited before the first step (the run would be unrecorded or have no current
    or PDF to plan on)."""
    for node in nodes:
        if node.name in REPORTED_EXITS and node.process.poll() is not None:
            lines = node.log_path.read_text(encoding='utf-8', errors='replace').splitlines()
            last = lines[-1].strip() if lines else '(its log is empty)'
            return (f'{node.name} exited ({node.process.returncode}) before the first step: '
                    f'{last} (log: {node.log_path})')
    return ''


def report_exits(nodes: list[NodeProcess], reported: set[int]) -> None:
    """Say once per process that a node of REPORTED_EXITS exited unasked (not one told to
    stop: the recorder once the mission finished, while a simulator with many planners still
    exits), where its log is and what the run now lacks."""
    for node in nodes:
        if (node.name in REPORTED_EXITS and not node.stop_requested
                and node.process.poll() is not None and node.process.pid not in reported):
            reported.add(node.process.pid)
            print(f'[mission] {node.name} exited ({node.process.returncode}): '
                  f'{REPORTED_EXITS[node.name]}; see {node.log_path}', flush=True)


def report_missing_summary(simulator: NodeProcess | None) -> None:
    """Say why there is no summary.json: the simulator never started, or how it ended."""
    if simulator is None:
        print('[mission] no summary: stopped before the simulator started', flush=True)
        return
    tail = simulator.log_path.read_text(encoding='utf-8', errors='replace').splitlines()[-5:]
    print(f'[mission] no summary: the simulator exited ({simulator.process.returncode}) without '
          f'writing one; the end of its log {simulator.log_path}:', flush=True)
    for line in tail:
        print(f'[mission]   {line}', flush=True)
