"""Mission runner: validate the scenario, start every node as its own process, show progress."""
from __future__ import annotations

import argparse
import ctypes
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from pdf_planner.core.vehicle.deployment import deploy_counted_fleet
from pdf_planner.core.ocean.hfradar import anchored_paths
from pdf_planner.core.scenario import (Scenario, ScenarioError, apply_overrides,
                                       default_scenario_path, load_scenario, package_config_path,
                                       scenario_from_mapping)
from pdf_planner.core.simulation.validation import validate_mission
from pdf_planner.domains import RUNNER_PID, DomainClaim, claim, refusal
from pdf_planner.files import DISK_FULL_EXIT, write_json_atomically
from pdf_planner.stack_dumps import STACK_DUMP_SIGNAL

PROGRESS_PATTERN = re.compile(r'progress (t_sim=.*)$')
STARTED_PATTERN = re.compile(r'\]: starting with \d+/\d+ planners')

STACK_DUMP_WAIT_S = 1.0
"""How long a node that does not stop gets to write its stacks before it is killed."""

DDS_PROFILES_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
DDS_PROFILES_FILE = 'fastdds_lockstep.xml'
"""Fast DDS profile of every node, unless the environment names one (see the file)."""

POLL_PERIOD_S = 0.1
"""How often the runner looks at its nodes (progress, exits) [s]."""

PR_SET_PDEATHSIG = 1
"""prctl option: the signal a process gets when its parent dies (linux/prctl.h)."""

BAG_BYTES_PER_AUV_STEP = 320
"""What the bag grows by per AUV and simulated step, with room to spare: its FleetState row,
HeadingCommand and their share of /clock and the indexes (docs/performance.md gives the size of
the paper's bag)."""

FREE_SPACE_MARGIN = 1.5
"""A run starts only with this many times its expected bag size free (plus RESERVE_BYTES)."""

RESERVE_FILE = '.space_reserve'
RESERVE_BYTES = 1 << 20
"""Space the runner keeps in the run's directory while it runs and gives up when the nodes have
stopped, so that a full disk still leaves room for summary.json and for mending the bag."""

MAX_RESTARTS = 5
"""--restart-planners starts one planner at most this many times again (a crash loop stops)."""

AUTO_SINGLE_MAX = 16
"""--planners-per-process auto: fleets up to this size get one planner process per AUV."""

AUTO_PROCESSES_PER_CORE = 2
"""--planners-per-process auto, larger fleets: planner processes per core (each holds numpy,
scipy, numba and rclpy, and wakes once per step)."""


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

    def restart(self) -> None:
        """Start the node again with the same command line, appending to its log."""
        self.process = launch(self.command, self.log_path, mode='a', keep_fds=self.keep_fds)
        self.restarts += 1


def parse_arguments(argv: list[str] | None) -> argparse.Namespace:
    """Command-line arguments of scripts/run_mission.sh."""
    parser = argparse.ArgumentParser(
        prog='run_mission.sh', description='Run a PDF-guided AUV mission (default: the paper\'s).')
    parser.add_argument('--scenario', type=Path, default=default_scenario_path(),
                        help='scenario YAML (default: the paper\'s Section V mission)')
    parser.add_argument('--hours', type=float, default=None,
                        help='simulated hours to run (default: the scenario\'s t_f)')
    parser.add_argument('--out', type=Path, default=None,
                        help='output directory (default: runs/<scenario>-<UTC time>)')
    parser.add_argument('--set', dest='assignments', action='append', default=[],
                        metavar='KEY=VALUE', help='override a scenario field, e.g. '
                        'planner.energy_weight=4 (repeatable)')
    parser.add_argument('--step-deadline', type=float, default=2.0,
                        help='wall seconds a planner may take for one step before it is stale')
    parser.add_argument('--progress-period', type=float, default=5.0, metavar='S',
                        help='wall seconds between progress lines (default: 5)')
    parser.add_argument('--max-real-time-factor', type=float, default=0.0, metavar='X',
                        help='step at most X times faster than real time, e.g. 1 to follow '
                        'the mission live (default: 0, as fast as the planners answer)')
    parser.add_argument('--no-record', action='store_true', help='do not record a bag')
    parser.add_argument('--live-view', type=int, default=None, metavar='PORT',
                        help='serve the scene live to Foxglove (Open connection, Foxglove '
                        'WebSocket, ws://127.0.0.1:PORT); 0 for any free port, logged')
    parser.add_argument('--planners-per-process', type=group_size_argument, default='auto',
                        metavar='N|auto',
                        help='planners sharing one process (planner_group), which reads each '
                        'fleet state, goal PDF and obstacle map once for them; 1: one '
                        '`planner` process per AUV; auto (default): 1 up to '
                        f'{AUTO_SINGLE_MAX} AUVs, beyond that {AUTO_PROCESSES_PER_CORE} '
                        'processes per core')
    parser.add_argument('--restart-planners', action='store_true',
                        help='start a planner process again when it dies before the mission '
                        'ends (it rejoins from the latched topics and the queued steps)')
    parser.add_argument('--external-planners', action='store_true',
                        help='start no planner: they run elsewhere (e.g. on the AUVs) on the '
                        'same ROS_DOMAIN_ID; the simulator waits for them')
    parser.add_argument('--keystore', type=Path, default=None, metavar='DIR',
                        help='start every node in its SROS2 enclave /pdf_planner/<node> of this '
                        'keystore (DDS-Security; `ros2 security`, from a system ROS 2 install, '
                        'makes it: the runner names the commands)')
    parser.add_argument('--domain-id', type=int, default=None, metavar='ID',
                        help='ROS_DOMAIN_ID of every node (default: the environment\'s); give '
                        'missions that run at the same time on one network their own')
    arguments = parser.parse_args(argv)
    if arguments.domain_id is not None and not 0 <= arguments.domain_id <= 101:
        parser.error(f'--domain-id: must be in 0..101, got {arguments.domain_id}')
    if arguments.live_view is not None:
        if not 0 <= arguments.live_view <= 65535:
            parser.error(f'--live-view: not a port, got {arguments.live_view}')
        if arguments.no_record:
            parser.error('--live-view: the scene comes from the recorder\'s process; drop '
                         '--no-record')
    if arguments.hours is not None and not arguments.hours > 0.0:
        parser.error(f'--hours: must be > 0, got {arguments.hours}')
    if not arguments.step_deadline > 0.0:
        parser.error(f'--step-deadline: must be > 0, got {arguments.step_deadline}')
    if not arguments.progress_period > 0.0:
        parser.error(f'--progress-period: must be > 0, got {arguments.progress_period}')
    if not (math.isfinite(arguments.max_real_time_factor)
            and arguments.max_real_time_factor >= 0.0):
        parser.error(f'--max-real-time-factor: must be >= 0 (0: unlimited), got '
                     f'{arguments.max_real_time_factor}')
    return arguments


def enclave_of(name: str) -> str:
    """The SROS2 enclave a node of the run uses: /pdf_planner/<node name>."""
    return f'/pdf_planner/{name.replace("-", "_")}'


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


def use_keystore(keystore: Path, names: list[str]) -> None:
    """Start every node in its SROS2 enclave of keystore (DDS-Security: authenticated,
    encrypted, access-controlled): set ROS_SECURITY_* for them, after checking that the
    keystore holds each enclave; ValueError with the commands that make the missing ones."""
    missing = [enclave_of(name) for name in names
               if not (keystore / 'enclaves' / enclave_of(name).lstrip('/')).is_dir()]
    if not (keystore / 'public').is_dir() or missing:
        commands = [] if (keystore / 'public').is_dir() else [
            f'ros2 security create_keystore {keystore}']
        commands += [f'ros2 security create_enclave {keystore} {enclave}' for enclave in missing]
        shown = '; '.join(commands[:4]) + (f'; ... ({len(commands)} in all)'
                                           if len(commands) > 4 else '')
        raise ValueError(f'--keystore {keystore}: not a keystore with this run\'s enclaves '
                         f'(needs sros2, from a system ROS 2 install): {shown}')
    os.environ.update(ROS_SECURITY_KEYSTORE=str(keystore.resolve()), ROS_SECURITY_ENABLE='true',
                      ROS_SECURITY_STRATEGY='Enforce')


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
    has written its threads' stacks to its log (pdf_planner.stack_dumps) for a diagnosis.

    A running node stops on SIGTERM as on SIGINT (finishing its work: the recorder its bag),
    and one still starting (importing, training) ends at once, without the traceback a
    KeyboardInterrupt would leave in its log. Ctrl-C (or SIGTERM) again while they stop cuts
    the grace to ESCALATED_GRACE_S (see STOPPING).
    """
    for node in nodes:
        if node.process.poll() is None:
            node.process.terminate()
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


def start_planners(arguments: argparse.Namespace, *, auv_count: int, common: dict[str, object],
                   log_dir: Path, keep_fds: tuple[int, ...]) -> list[NodeProcess]:
    """The planner processes of planner_processes, started: a `planner` for a single AUV, a
    planner_group for several."""
    return [start_node(name, 'planner', {**common, 'auv_id': ids[0]}, log_dir=log_dir,
                       keep_fds=keep_fds, namespace=f'/auv_{ids[0]}') if len(ids) == 1 else
            start_node(name, 'planner_group', {**common, 'auv_ids': ids}, log_dir=log_dir,
                       keep_fds=keep_fds)
            for name, ids in planner_processes(arguments, auv_count)]


def restart_dead(planners: list[NodeProcess], *, running: bool) -> None:
    """Start again every planner process that died while the mission runs (MAX_RESTARTS)."""
    for node in planners:
        if not running or node.process.poll() is None or node.abandoned:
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


def follow_progress(log_path: Path, position: int) -> tuple[int, bool]:
    """Print the simulator's new progress lines from its log; return the new read position and
    whether the new lines say that it started stepping."""
    started = False
    with log_path.open('r', encoding='utf-8', errors='replace') as log:
        log.seek(position)
        for line in log:
            started = started or bool(STARTED_PATTERN.search(line))
            match = PROGRESS_PATTERN.search(line.rstrip())
            if match:
                print(f'[mission] {match.group(1)}', flush=True)
        return log.tell(), started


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


REPORTED_EXITS = {
    'recorder': 'the rest of the run is not recorded',
    'current_field': 'planners fall back to their cached current windows',
    'mixture_optimizer': 'planners keep the PDF snapshots they have'}
"""Nodes whose exit once stepping has begun the mission outlives, and what it then lacks
(before the first step such an exit stops the mission: startup_failure)."""


def report_exits(nodes: list[NodeProcess], reported: set[int]) -> None:
    """Say once per process that a node of REPORTED_EXITS exited, where its log is and what
    the run now lacks."""
    for node in nodes:
        if (node.name in REPORTED_EXITS and node.process.poll() is not None
                and node.process.pid not in reported):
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


def expected_bag_bytes(scenario: Scenario) -> int:
    """About how large the run's bag grows: BAG_BYTES_PER_AUV_STEP per AUV and step."""
    count = scenario.settings.fleet.count
    return BAG_BYTES_PER_AUV_STEP * count * (scenario.time.step_count + 1)


def check_free_space(out: Path, *, bag_bytes: int) -> None:
    """ValueError unless the file system of out has room for the bag (with FREE_SPACE_MARGIN)
    and the run's other files: a run that fills the disk stops with its bag cut short."""
    existing = next(parent for parent in [out, *out.parents] if parent.exists())
    free = shutil.disk_usage(existing).free
    needed = int(bag_bytes * FREE_SPACE_MARGIN) + RESERVE_BYTES
    if free < needed:
        raise ValueError(f'--out {out}: {free / 1e6:.1f} MB free on its file system, the run '
                         f'needs about {needed / 1e6:.1f} MB (its bag {bag_bytes / 1e6:.1f} MB); '
                         'free space, choose another --out, shorten --hours or use --no-record')


def disk_full(nodes: list[NodeProcess]) -> str:
    """'disk full: ...' with the recorder's last words if it stopped because the bag could not
    grow (pdf_planner.files.DISK_FULL_EXIT), else ''."""
    for node in nodes:
        if node.name == 'recorder' and node.process.poll() == DISK_FULL_EXIT:
            lines = node.log_path.read_text(encoding='utf-8', errors='replace').splitlines()
            said = next((line.split(']: ', 1)[-1] for line in reversed(lines)
                         if 'bag kept' in line), 'the recorder could not write')
            return f'{said} (the mission is stopped: it would go on unrecorded)'
    return ''


def mend_bag(bag: Path) -> None:
    """Make a bag the recorder could not finalize readable (pdf_planner.bag.recover_bag), or
    say how to once there is room."""
    if not bag.is_dir() or (bag / 'metadata.yaml').is_file():
        return
    from pdf_planner.bag import recover_bag     # here: rclpy's serialization, only if needed
    try:
        report = recover_bag(bag)
    except OSError as error:
        command = f"from pdf_planner.bag import recover_bag; recover_bag('{bag}')"
        print(f'[mission] the bag {bag} is not finalized and could not be mended ({error}); '
              f'once there is room: python -c "{command}"', file=sys.stderr, flush=True)
        return
    print(f'[mission] bag {bag} mended: {report.message_count} messages kept', flush=True)


def read_summary(path: Path) -> dict | None:
    """summary.json as written by the simulator, None if it is missing or not whole."""
    try:
        summary = json.loads(path.read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return None
    return summary if isinstance(summary, dict) else None


def refuse_used_output(out: Path) -> None:
    """ValueError unless out is new or an empty directory: a run there would overwrite an
    earlier run's logs and summary, and the recorder refuses an existing bag (the mission would
    go on unrecorded, next to the old bag)."""
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        kind = 'a directory that is not empty' if out.is_dir() else 'not a directory'
        raise ValueError(f'--out {out}: {kind}; give a new directory (or remove this one)')


def claim_domain(domain_id: int | None) -> DomainClaim:
    """Use domain_id (default: the environment's ROS_DOMAIN_ID) if no other run on this machine
    does; ValueError with what to do otherwise. Keep the claim while the run lasts (the nodes
    inherit it)."""
    if domain_id is not None:
        os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    text = os.environ.get('ROS_DOMAIN_ID', '0')
    try:
        domain_id = int(text)
    except ValueError:
        raise ValueError(f'ROS_DOMAIN_ID: not an integer: {text!r}') from None
    held = claim(domain_id)
    if held is None:
        raise ValueError(refusal(domain_id))
    return held


def run(arguments: argparse.Namespace) -> int:
    """Run one mission; return the process exit code."""
    raw = apply_overrides(load_scenario(arguments.scenario).raw, arguments.assignments)
    redeployed = deploy_counted_fleet(raw, arguments.assignments)
    if redeployed:
        print(f'[mission] {redeployed}', flush=True)
    scenario = scenario_from_mapping(raw, source_path=arguments.scenario)
    if arguments.hours is not None:
        raw['time'] = {**raw['time'], 'end_s': scenario.time.start_s + arguments.hours * 3600.0}
        scenario = scenario_from_mapping(raw, source_path=arguments.scenario)
    validate_mission(scenario)
    auv_count = scenario.settings.fleet.count
    if arguments.keystore is not None:
        use_keystore(arguments.keystore, node_names(arguments, auv_count))
    started = time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())
    out = arguments.out or Path('runs') / f'{scenario.name}-{started}'
    refuse_used_output(out)
    if not arguments.no_record:
        check_free_space(out, bag_bytes=expected_bag_bytes(scenario))
    domain = claim_domain(arguments.domain_id)
    out.mkdir(parents=True, exist_ok=True)
    reserve = out / RESERVE_FILE
    reserve.write_bytes(bytes(RESERVE_BYTES))
    log_dir = out / 'logs'
    log_dir.mkdir(exist_ok=True)
    hfradar = (raw.get('current') or {}).get('hfradar')
    if isinstance(hfradar, dict) and 'path' in hfradar:
        hfradar['path'] = anchored_paths(hfradar['path'], arguments.scenario.parent)
    scenario_path = (out / 'scenario.yaml').resolve()
    scenario_path.write_text(yaml.safe_dump(raw, sort_keys=False), encoding='utf-8')
    summary_path = (out / 'summary.json').resolve()
    os.environ.setdefault(DDS_PROFILES_VARIABLE, str(package_config_path(DDS_PROFILES_FILE)))
    print(f'[mission] {scenario.name}: {auv_count} AUVs, t_f = {scenario.time.end_s:g} s, '
          f'ROS_DOMAIN_ID {domain.domain_id}, output in {out}', flush=True)
    print(f'[mission] Fast DDS profile: {os.environ[DDS_PROFILES_VARIABLE]}', flush=True)

    nodes: list[NodeProcess] = []
    planners: list[NodeProcess] = []
    simulator: NodeProcess | None = None
    interrupted = False
    failure = ''
    wall_start = time.monotonic()
    try:
        common = {'scenario': scenario_path}
        keep_fds = domain.descriptors()
        if not arguments.no_record:
            nodes.append(start_node('recorder', 'recorder', {
                **common, 'output_dir': (out / 'bag').resolve(), 'use_sim_time': True,
                'visualize': True,
                'live_port': -1 if arguments.live_view is None else arguments.live_view},
                log_dir=log_dir, keep_fds=keep_fds))
        nodes.append(start_node('current_field', 'current_field', common, log_dir=log_dir,
                                keep_fds=keep_fds))
        nodes.append(start_node('mixture_optimizer', 'mixture_optimizer', common,
                                log_dir=log_dir, keep_fds=keep_fds))
        planners.extend(start_planners(arguments, auv_count=auv_count, common=common,
                                       log_dir=log_dir, keep_fds=keep_fds))
        nodes.extend(planners)
        simulator = start_node('simulator', 'simulator', {
            **common, 'summary_path': summary_path, 'step_deadline_s': arguments.step_deadline,
            'progress_period_s': arguments.progress_period,
            'max_real_time_factor': arguments.max_real_time_factor,
            'min_fleet_subscribers': fleet_readers(arguments, auv_count)},
            log_dir=log_dir, keep_fds=keep_fds)
        nodes.append(simulator)
        position = 0
        stepping = False
        reported: set[int] = set()
        while simulator.process.poll() is None:
            time.sleep(POLL_PERIOD_S)
            position, started_now = follow_progress(simulator.log_path, position)
            if started_now and not stepping:
                print(f'[mission] stepping after {time.monotonic() - wall_start:.1f} s of '
                      'start-up', flush=True)
            stepping = stepping or started_now
            failure = disk_full(nodes) or ('' if stepping else startup_failure(nodes))
            if failure:
                break
            report_exits(nodes, reported)
            if arguments.restart_planners:
                restart_dead(planners, running=simulator.process.poll() is None)
        follow_progress(simulator.log_path, position)
    except KeyboardInterrupt:
        interrupted = True
        print('[mission] interrupted: stopping every node', flush=True)
    finally:
        STOPPING.begun = True
        reserve.unlink(missing_ok=True)     # room for the summary and a bag to mend
        recorders = [node for node in nodes if node.name == 'recorder']
        stop_nodes([node for node in nodes if node.name != 'recorder'])
        stop_nodes(recorders)          # last, so that it records the others' final messages
        domain.release()
    wall_s = time.monotonic() - wall_start
    if failure:
        print(f'[mission] ERROR: {failure}; every node stopped', file=sys.stderr, flush=True)
        if not stepping:
            return 1
    if not arguments.no_record:
        mend_bag(out / 'bag')
    summary = read_summary(summary_path)
    if summary is None:
        report_missing_summary(simulator)
        return 130 if interrupted else 1
    summary['total_wall_s'] = wall_s
    summary['planner_restarts'] = {node.name: node.restarts for node in planners
                                   if node.restarts}
    summary['bag'] = None if arguments.no_record else str((out / 'bag').resolve())
    if failure:
        summary['stopped_because'] = failure
    write_json_atomically(summary_path, summary)
    if failure:
        return 1
    outcome = 'done' if summary.get('completed') else 'stopped early'
    print(f'[mission] {outcome} in {wall_s:.1f} s wall: real-time factor '
          f'{summary["real_time_factor"]:.0f}, {summary["collision_count"]} collisions, '
          f'summary in {summary_path}', flush=True)
    return 0 if summary.get('completed') else 130


def interrupt(signum: int, frame: object) -> None:
    """SIGINT and SIGTERM stop the mission like Ctrl-C; once the nodes are being stopped, a
    second one hurries them (SIGKILL within ESCALATED_GRACE_S) instead of interrupting the
    stopping."""
    if not STOPPING.begun:
        raise KeyboardInterrupt
    if not STOPPING.hurry:
        STOPPING.hurry = True
        print(f'[mission] interrupted again: nodes still running are killed in '
              f'{ESCALATED_GRACE_S:g} s', flush=True)


def main(argv: list[str] | None = None) -> int:
    """Entry point of scripts/run_mission.sh; bad input gives a message, not a traceback.

    The signal handlers are installed explicitly: a runner started in the background by a
    non-interactive shell inherits SIGINT ignored, and Ctrl-C / kill must still stop it cleanly.
    """
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, interrupt)
    arguments = parse_arguments(argv)
    try:
        return run(arguments)
    except (ScenarioError, ValueError, OSError) as error:
        print(f'[mission] ERROR: {error}', file=sys.stderr, flush=True)
        return 2


if __name__ == '__main__':
    sys.exit(main())
