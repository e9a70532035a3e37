"""The runner's command line (scripts/run_mission.sh): its arguments, checked, and its signals."""
from __future__ import annotations

import argparse
import math
import signal
import sys
from pathlib import Path

from pdf_planner.core.scenario import ScenarioError, default_scenario_path
from pdf_planner.runner.layout import group_size_argument
from pdf_planner.runner.mission import run
from pdf_planner.runner.supervision import ESCALATED_GRACE_S, STOPPING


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
                        metavar='N|simulator|auto',
                        help='where the planners run, each its own node and command topic '
                        'whatever the layout: simulator (the default, auto): in the '
                        "simulator's process, stepped without a DDS round trip; N: in planner "
                        'processes of N (planner_group, which reads each fleet state, goal PDF '
                        'and obstacle map once for them); 1: one `planner` process per AUV')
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
