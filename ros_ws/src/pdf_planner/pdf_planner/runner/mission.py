"""One mission: the scenario assembled and validated, the domain claimed, every node started
and watched while the simulator steps, then stopped, the bag mended and the summary completed."""
from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import time
from pathlib import Path

import yaml

from pdf_planner.core.ocean.hfradar import anchored_paths
from pdf_planner.core.scenario import load_scenario, package_config_path
from pdf_planner.core.simulation.validation import validate_mission
from pdf_planner.runner.disk import (RESERVE_BYTES, RESERVE_FILE, check_free_space, disk_full,
                                     expected_bag_bytes, mend_bag, refuse_used_output)
from pdf_planner.runner.domains import DomainClaim, claim, refusal
from pdf_planner.runner.layout import (fleet_readers, hosted_planners, node_names,
                                       planner_processes)
from pdf_planner.runner.security import use_keystore
from pdf_planner.runner.supervision import (POLL_PERIOD_S, STOPPING, NodeProcess, report_exits,
                                            report_missing_summary, restart_dead, start_node,
                                            startup_failure, stop_nodes)
from pdf_planner.support.files import write_json_atomically
from pdf_planner.support.progress import ProgressReader, progress_line


SIMULATOR_EXIT_S = 10.0
"""How long the simulator may take to exit once its summary is written [s]; then it is stopped
(its work is done: a thousand planner nodes take minutes to destroy)."""

DDS_PROFILES_VARIABLE = 'FASTRTPS_DEFAULT_PROFILES_FILE'
DDS_PROFILES_FILE = 'fastdds_lockstep.xml'
"""Fast DDS profile of every node, unless the environment names one (see the file)."""


def read_summary(path: Path) -> dict | None:
    """summary.json as written by the simulator, None if it is missing or not whole."""
    try:
        summary = json.loads(path.read_text(encoding='utf-8'))
    except (OSError, ValueError):
        return None
    return summary if isinstance(summary, dict) else None


def start_planners(arguments: argparse.Namespace, *, auv_count: int, common: dict[str, object],
                   log_dir: Path, keep_fds: tuple[int, ...]) -> list[NodeProcess]:
    """The planner processes of planner_processes, started: a `planner` for a single AUV, a
    planner_group for several."""
    return [start_node(name, 'planner', {**common, 'auv_id': ids[0]}, log_dir=log_dir,
                       keep_fds=keep_fds, namespace=f'/auv_{ids[0]}') if len(ids) == 1 else
            start_node(name, 'planner_group', {**common, 'auv_ids': ids}, log_dir=log_dir,
                       keep_fds=keep_fds)
            for name, ids in planner_processes(arguments, auv_count)]


def batched_commands(ids: list[int]) -> dict[str, object]:
    """The recorder's batched_commands parameter: the commands of the planners the simulator
    hosts come in its batches (none: unset)."""
    return {'batched_commands': ids} if ids else {}


def planner_ids(ids: list[int]) -> dict[str, object]:
    """The simulator's planner_ids parameter for the planners it hosts (none: unset)."""
    return {'planner_ids': ids} if ids else {}


def report_unanswered_steps(unanswered_steps: list[int]) -> None:
    """Warn if any step was integrated without a planner's answer (summary.json's
    unanswered_steps): its AUV kept its last command, so this run's trajectories depend on the
    machine's timing, and another run of the same scenario may differ."""
    late = {auv: count for auv, count in enumerate(unanswered_steps) if count}
    if late:
        counts = ', '.join(f'AUV {auv} {count}' for auv, count in late.items())
        print(f'[mission] WARNING: steps integrated without their planner\'s answer (it '
              f'missed step_deadline_s and went stale): {counts}. Those AUVs kept their last '
              'command, so this run is not the scenario\'s reproducible one', file=sys.stderr,
              flush=True)


def step_feed_name() -> str:
    """The name of this run's step feed from the simulator to the recorder (unique on the
    machine while the runner lives: pdf_planner.bag.feed)."""
    return f'pdf_planner_runner_{os.getpid()}_step_feed'


def follow_progress(progress: ProgressReader) -> set[str]:
    """Print the simulator's new progress records; the events they report ('started' when
    stepping starts, 'finished' once the mission and its summary are done)."""
    events = set()
    for record in progress.new_records():
        events.add(record.get('event'))
        if record.get('event') == 'progress':
            print(f'[mission] {progress_line(record)}', flush=True)
    return events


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
    scenario = load_scenario(arguments.scenario, arguments.assignments)
    if arguments.hours is not None:
        scenario = load_scenario(arguments.scenario, [
            *arguments.assignments,
            f'time.end_s={scenario.time.start_s + arguments.hours * 3600.0!r}'])
    for note in scenario.notes:
        print(f'[mission] {note}', flush=True)
    raw = copy.deepcopy(dict(scenario.raw))      # the copy the run directory keeps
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
    progress_path = (out / 'progress.jsonl').resolve()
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
        feed = {} if arguments.no_record else {'step_feed': step_feed_name()}
        if not arguments.no_record:
            nodes.append(start_node('recorder', 'recorder', {
                **common, **feed, 'output_dir': (out / 'bag').resolve(), 'recorded_clock': True,
                'visualize': True,
                'live_port': -1 if arguments.live_view is None else arguments.live_view,
                **batched_commands(hosted_planners(arguments, auv_count))},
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
            'progress_period_s': arguments.progress_period, 'progress_path': progress_path,
            'max_real_time_factor': arguments.max_real_time_factor,
            'min_fleet_subscribers': fleet_readers(arguments, auv_count),
            'min_command_subscribers': 0 if arguments.no_record else 1, **feed,
            **planner_ids(hosted_planners(arguments, auv_count))},
            log_dir=log_dir, keep_fds=keep_fds)
        nodes.append(simulator)
        progress = ProgressReader(progress_path)
        stepping = False
        finished_at_s: float | None = None
        reported: set[int] = set()
        while simulator.process.poll() is None:
            time.sleep(POLL_PERIOD_S)
            events = follow_progress(progress)
            if 'started' in events and not stepping:
                print(f'[mission] stepping after {time.monotonic() - wall_start:.1f} s of '
                      'start-up', flush=True)
            stepping = stepping or 'started' in events
            if 'finished' in events:
                # the recorder stops while the simulator exits: it takes the last messages
                # until they stop coming (nodes.recorder.record_until_drained)
                finished_at_s = time.monotonic()
                for node in nodes:
                    if node.name == 'recorder':
                        node.request_stop()
            if (finished_at_s is not None
                    and time.monotonic() - finished_at_s > SIMULATOR_EXIT_S):
                print(f'[mission] the simulator is still exiting {SIMULATOR_EXIT_S:g} s after '
                      'its summary (destroying its nodes): stopping it', flush=True)
                break
            failure = disk_full(nodes) or ('' if stepping else startup_failure(nodes))
            if failure:
                break
            report_exits(nodes, reported)
            if arguments.restart_planners:
                restart_dead(planners, running=simulator.process.poll() is None)
        follow_progress(progress)
    except KeyboardInterrupt:
        interrupted = True
        print('[mission] interrupted: stopping every node', flush=True)
    finally:
        STOPPING.begun = True
        reserve.unlink(missing_ok=True)     # room for the summary and a bag to mend
        recorders = [node for node in nodes if node.name == 'recorder']
        others = [node for node in nodes if node.name != 'recorder']
        if all(node.stop_requested for node in recorders):
            stop_nodes(others + recorders)      # the mission is done: all at once
        else:
            stop_nodes(others)
            stop_nodes(recorders)      # last, so that it records the others' final messages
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
    report_unanswered_steps(summary.get('unanswered_steps', []))
    outcome = 'done' if summary.get('completed') else 'stopped early'
    print(f'[mission] {outcome} in {wall_s:.1f} s wall: real-time factor '
          f'{summary["real_time_factor"]:.0f}, {summary["collision_count"]} collisions, '
          f'summary in {summary_path}', flush=True)
    return 0 if summary.get('completed') else 130
