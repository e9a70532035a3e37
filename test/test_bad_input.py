"""Malformed messages and service requests on every input of every node: logged, dropped, harmless.

The same mission runs twice through the mission runner, once clean and once while an injector
publishes malformed messages on every node's input topics and sends malformed current queries;
every node must log the drop, keep running, and the mission's result must be identical.
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

from builtin_interfaces.msg import Time
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from interface_samples import fleet_state
from mission_fixtures import small_scenario
from pdf_planner.nodes import topics
from pdf_planner_msgs.msg import (FleetState, GaussianMixture, HeadingCommand, ObstacleDetection,
                                  ObstacleMap)
from pdf_planner_msgs.srv import CurrentVelocity
from ros_helpers import ros_context

AUV_COUNT = 3
END_S = 900.0
NAN = math.nan
REAL_TIME_FACTOR = 100
"""Both runs are paced (9 s of wall time): unpaced, 900 steps of 3 AUVs can end before the
injector's endpoints are matched. The lockstep makes the results independent of the pace."""
INJECT_EVERY_STEPS = 10
"""A batch of malformed inputs every this many simulated steps (a flood would only starve
the planners of CPU, which is a different test)."""


def bad_fleet_states() -> list[FleetState]:
    """FleetStates no planner may answer: NaN or inf positions, unknown ids, no vehicles,
    arrays of different lengths."""
    everyone = range(AUV_COUNT)
    short_energy = fleet_state(9, [(auv, 5000.0, 1000.0) for auv in everyone])
    short_energy.energy = short_energy.energy[:-1]
    return [
        fleet_state(5, [(auv, NAN, 1000.0) for auv in everyone]),
        fleet_state(6, [(auv, math.inf, 1000.0) for auv in everyone]),
        fleet_state(7, [(99, 5000.0, 1000.0), (AUV_COUNT, 5000.0, 1000.0)]),
        fleet_state(8, []),
        short_energy]


def bad_mixtures() -> list[GaussianMixture]:
    """Snapshots every planner must refuse."""
    def mixture(**changes) -> GaussianMixture:
        fields = dict(stamp=Time(sec=0), time_s=0.0, valid_until_s=1e6, roi_x_min=0.0,
                      roi_x_max=90000.0, roi_y_min=0.0, roi_y_max=82510.0,
                      mean_x=[1.0e4, 5.0e4], mean_y=[2.0e4, 6.0e4], cov_xx=[4.0e7, 3.0e7],
                      cov_xy=[1.0e6, -2.0e6], cov_yy=[5.0e7, 2.0e7], weights=[0.25, 0.75])
        fields.update(changes)
        return GaussianMixture(**fields)
    return [mixture(weights=[0.5, 0.75]),                   # weights do not sum to 1
            mixture(mean_x=[1.0e4, NAN]),                   # NaN
            mixture(cov_xx=[4.0e7, 3.0e7, 1.0e7]),          # wrong array length
            mixture(cov_xx=[-4.0e7, 3.0e7]),                # not positive definite
            mixture(valid_until_s=-1.0),                    # valid before it starts
            mixture(roi_x_max=math.inf)]


def bad_obstacle_map() -> ObstacleMap:
    """Only malformed obstacles: degenerate, non-convex, NaN, unequal vertex arrays."""
    def detection(obstacle_id: int, xs: list[float], ys: list[float]) -> ObstacleDetection:
        return ObstacleDetection(obstacle_id=obstacle_id, vertices_x=xs, vertices_y=ys)
    return ObstacleMap(obstacles=[
        detection(0, [1000.0, 2000.0, 3000.0], [1000.0, 1000.0, 1000.0]),       # collinear
        detection(1, [0.0, 4000.0, 2000.0, 4000.0, 0.0],
                  [0.0, 0.0, 2000.0, 4000.0, 4000.0]),                         # non-convex
        detection(2, [0.0, NAN, 4000.0], [0.0, 0.0, 4000.0]),
        detection(3, [0.0, 4000.0, 4000.0, 0.0], [0.0, 0.0, 4000.0]),
        detection(4, [0.0, 1.0], [0.0, 1.0])])


def bad_commands(auv_id: int, step: int) -> list[HeadingCommand]:
    """Heading commands the simulator must refuse (step: the step open, as far as we know)."""
    return [HeadingCommand(auv_id=auv_id, step=step, heading_rad=NAN, speed_mps=2.0),
            HeadingCommand(auv_id=auv_id, step=step, heading_rad=0.0, speed_mps=-1.0),
            HeadingCommand(auv_id=99, step=0, heading_rad=0.0, speed_mps=2.0),
            HeadingCommand(auv_id=auv_id, step=10 ** 12, heading_rad=0.0, speed_mps=2.0)]


def bad_queries() -> list[CurrentVelocity.Request]:
    """Current queries the service must refuse."""
    return [CurrentVelocity.Request(x=[1000.0, 2000.0], y=[1000.0], t=[0.0]),
            CurrentVelocity.Request(x=[NAN], y=[1000.0], t=[0.0]),
            CurrentVelocity.Request(x=[1.0e7], y=[1000.0], t=[0.0]),
            CurrentVelocity.Request(x=[1000.0], y=[1000.0], t=[1.0e9])]


def run_mission(scenario: Path, out: Path, environment: dict[str, str]) -> subprocess.Popen:
    """Start the runner (generous deadline: no planner goes stale, so runs are deterministic)."""
    out.mkdir(parents=True)
    log = (out.parent / f'{out.name}.runner.log').open('w', encoding='utf-8')
    return subprocess.Popen(
        [sys.executable, '-m', 'pdf_planner.runner', '--scenario', str(scenario),
         '--out', str(out), '--no-record', '--step-deadline', '30',
         '--max-real-time-factor', str(REAL_TIME_FACTOR),
         '--planners-per-process', '1'],     # every fleet state and command crosses DDS
        stdout=log, stderr=subprocess.STDOUT, env=environment)


def inject_until_done(runner: subprocess.Popen) -> dict[str, int]:
    """Publish malformed inputs on every node's topics and query the service, until the end."""
    counts = {'published': 0, 'replayed': 0, 'refused_queries': 0}
    with ros_context() as context:
        node = Node('injector', context=context)
        seen: list[FleetState] = []
        node.create_subscription(FleetState, topics.FLEET_STATE, seen.append, topics.STEPPED)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        while not seen and runner.poll() is None:   # inject once the mission has started,
            executor.spin_once(timeout_sec=0.1)     # so that no injector counts as a planner
        fleet = node.create_publisher(FleetState, topics.FLEET_STATE, topics.STEPPED)
        pdf = node.create_publisher(GaussianMixture, topics.GOAL_PDF, topics.LATCHED)
        obstacles = node.create_publisher(ObstacleMap, topics.OBSTACLES, topics.LATCHED)
        commands = [node.create_publisher(
            HeadingCommand, f'{topics.auv_namespace(auv)}/{topics.HEADING_COMMAND}',
            topics.STEPPED) for auv in range(AUV_COUNT)]
        answers: list[HeadingCommand] = []
        node.create_subscription(
            HeadingCommand, f'{topics.auv_namespace(0)}/{topics.HEADING_COMMAND}',
            answers.append, topics.STEPPED)
        client = node.create_client(CurrentVelocity, topics.CURRENT_VELOCITY,
                                    qos_profile=topics.SERVICE)
        futures = []
        try:
            injected_at = -INJECT_EVERY_STEPS
            while runner.poll() is None:
                executor.spin_once(timeout_sec=0.02)
                real = [state for state in seen if state.step >= 1
                        and list(state.auv_id) == list(range(AUV_COUNT))
                        and len(state.energy) == AUV_COUNT
                        and all(math.isfinite(x) for x in state.x)]
                if not real or real[-1].step < injected_at + INJECT_EVERY_STEPS:
                    continue
                if fleet.get_subscription_count() < AUV_COUNT or not all(
                        publisher.get_subscription_count() for publisher in commands):
                    continue                    # not matched yet: the nodes would not hear it
                injected_at = real[-1].step
                for message in bad_fleet_states():
                    fleet.publish(message)
                mixtures = bad_mixtures()     # one per batch: latched readers keep only the last
                pdf.publish(mixtures[counts['published'] % len(mixtures)])
                obstacles.publish(bad_obstacle_map())
                for auv, publisher in enumerate(commands):
                    for message in bad_commands(auv, real[-1].step):
                        publisher.publish(message)
                counts['published'] += 1
                if len(real) >= 2 and answers:           # repeated, out-of-order steps
                    fleet.publish(real[-2])
                    commands[0].publish(answers[0])
                    counts['replayed'] += 1
                if client.service_is_ready():
                    futures += [client.call_async(request) for request in bad_queries()]
        finally:
            executor.shutdown()
            node.destroy_node()
        counts['refused_queries'] = sum(
            1 for future in futures if future.done() and not future.result().success
            and future.result().message)
        counts['accepted_queries'] = sum(
            1 for future in futures if future.done() and future.result().success)
    return counts


def test_malformed_inputs_are_dropped_and_change_nothing(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=AUV_COUNT, end_s=END_S,
                              track_detection={'grid_cells': [32, 32]},
                              planner={'current_horizon_s': 60.0})
    environment = {**os.environ, 'XDG_CACHE_HOME': str(tmp_path / 'cache')}
    clean = run_mission(scenario, tmp_path / 'clean', environment)
    assert clean.wait(timeout=180) == 0, (tmp_path / 'clean.runner.log').read_text()
    attacked = run_mission(scenario, tmp_path / 'attacked', environment)
    counts = inject_until_done(attacked)
    assert attacked.wait(timeout=60) == 0, (tmp_path / 'attacked.runner.log').read_text()
    assert counts['published'] > 10 and counts['replayed'] > 0, counts
    assert counts['refused_queries'] > 0 and counts['accepted_queries'] == 0, counts

    results = [json.loads((tmp_path / run / 'summary.json').read_text(encoding='utf-8'))
               for run in ('clean', 'attacked')]
    for key in ('energy_per_auv', 'min_auv_separation_m', 'collision_count',
                'stale_planners_at_end', 'simulated_s', 'completed'):
        assert results[0][key] == results[1][key], key
    logs = {path.stem: path.read_text(encoding='utf-8')
            for path in (tmp_path / 'attacked' / 'logs').glob('*.log')}
    for auv in range(AUV_COUNT):
        log = logs[f'planner_{auv}']
        for reason in ('position is not finite', 'unknown AUV id', f'no valid state of AUV {auv}',
                       'repeated or out of order', 'weights: must sum to 1',
                       'GaussianMixture.cov_xx', 'not positive definite', 'valid_until_s',
                       'not convex', 'degenerate'):
            assert reason in log, (auv, reason)
    for reason in ('invalid command', 'unknown auv_id', 'open step is'):
        assert reason in logs['simulator'], reason
    assert 'refused a current query' in logs['current_field']
