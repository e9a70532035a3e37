"""Same scenario and seed, different scheduling or planner processes: the same trajectories,
bit for bit."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import rclpy
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile

from mission_fixtures import small_scenario
from pdf_planner.bag import iter_raw_messages
from pdf_planner.msgs.fleet import decode_fleet_state
from pdf_planner.msgs.heading import LAYOUT as HEADING_LAYOUT
from pdf_planner.nodes import topics
from pdf_planner.nodes.current_field import CurrentFieldNode
from pdf_planner.nodes.mixture_optimizer import MixtureOptimizerNode
from pdf_planner.nodes.planner import PlannerNode
from pdf_planner.nodes.planner_group import create_group
from pdf_planner.nodes.simulator import create_simulator
from pdf_planner_msgs.msg import FleetState, HeadingCommand
from ros_helpers import ros_context, spin_until

AUV_COUNT = 3


def run_loop(scenario, cache_dir, executor_class, *, layout: str = 'nodes') -> np.ndarray:
    """Run the closed loop in one process on executor_class, the planners as nodes of their
    own ('nodes'), as one planner_group ('group') or hosted by the simulator ('simulator', the
    runner's default: commands and states handed over without DDS); return (steps, AUVs, 2)
    positions."""
    states: list[FleetState] = []
    with ros_context() as context:
        common = [Parameter('scenario', value=str(scenario))]
        planners = {
            'nodes': lambda: [
                PlannerNode(context=context, namespace=topics.auv_namespace(auv),
                            parameter_overrides=common + [Parameter('auv_id', value=auv)])
                for auv in range(AUV_COUNT)],
            'group': lambda: create_group(context, common + [
                Parameter('auv_ids', value=list(range(AUV_COUNT)))]),
            'simulator': lambda: []}[layout]()
        nodes = [
            CurrentFieldNode(context=context, parameter_overrides=common + [
                Parameter('cache_dir', value=str(cache_dir))]),
            MixtureOptimizerNode(context=context, parameter_overrides=common), *planners]
        hosted = [Parameter('planner_ids', value=list(range(AUV_COUNT)))]
        simulator, *hosted_nodes = create_simulator(context, common + [
            Parameter('step_deadline_s', value=30.0),
            *(hosted if layout == 'simulator' else [])])
        nodes += hosted_nodes
        assert len(hosted_nodes) == (AUV_COUNT + 1 if layout == 'simulator' else 0)
        listener = rclpy.create_node('trajectory_listener', context=context)
        # keep all: with the planners in the simulator's process, the steps come in bursts
        # that this listener, on the same executor, takes only afterwards
        listener.create_subscription(FleetState, topics.FLEET_STATE, states.append,
                                     QoSProfile(history=HistoryPolicy.KEEP_ALL,
                                                reliability=topics.STEPPED.reliability,
                                                durability=topics.STEPPED.durability))
        commands: list[HeadingCommand] = []     # a tool on a hosted planner's topic
        listener.create_subscription(
            HeadingCommand, f'{topics.auv_namespace(0)}/{topics.HEADING_COMMAND}',
            commands.append, QoSProfile(history=HistoryPolicy.KEEP_ALL,
                                        reliability=topics.STEPPED.reliability,
                                        durability=topics.STEPPED.durability))
        executor = executor_class(context=context)
        for node in [*nodes, simulator, listener]:
            executor.add_node(node)
        try:
            # one reader of the fleet state per planner process (and the listener)
            readers = {'nodes': AUV_COUNT, 'group': 1, 'simulator': 0}[layout] + 1
            assert spin_until(executor, lambda: simulator.fleet_publisher.get_subscription_count()
                              == readers, timeout_s=10.0)
            assert spin_until(executor, lambda: simulator.finished, timeout_s=120.0)
            assert spin_until(executor, lambda: len(states) == simulator.step_index + 1,
                              timeout_s=10.0)
            # the tool's last commands may still wait in its queue behind the states
            spin_until(executor, lambda: bool(commands)
                       and commands[-1].step >= simulator.step_index - 1, timeout_s=10.0)
        finally:
            executor.shutdown()
            for node in [*nodes, simulator, listener]:
                node.destroy_node()
    assert not simulator.barrier.stale.any()
    # every step's command from the match on (DDS matches the listener a few steps in on a
    # loaded machine; the last may come after the listener stopped listening)
    steps = [command.step for command in commands]
    assert steps == list(range(steps[0], steps[-1] + 1)), steps
    assert steps[0] <= simulator.step_index // 2 and steps[-1] >= simulator.step_index - 1, steps
    return np.array([np.column_stack([state.x, state.y]) for state in states])


def test_trajectories_do_not_depend_on_the_executor(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=AUV_COUNT, end_s=240.0,
                              track_detection={'grid_cells': [32, 32]})
    single = run_loop(scenario, tmp_path / 'cache', SingleThreadedExecutor)
    multi = run_loop(scenario, tmp_path / 'cache', MultiThreadedExecutor)
    grouped = run_loop(scenario, tmp_path / 'cache', SingleThreadedExecutor, layout='group')
    hosted = run_loop(scenario, tmp_path / 'cache', SingleThreadedExecutor, layout='simulator')
    assert single.shape == (241, AUV_COUNT, 2)
    assert np.all(np.hypot(*(single[-1] - single[0]).T) > 200.0)
    np.testing.assert_array_equal(single, multi)
    np.testing.assert_array_equal(single, grouped)
    np.testing.assert_array_equal(single, hosted)


def run_runner(scenario: Path, out: Path, cache: Path, *options: str) -> dict:
    """One mission through the runner (a deadline no planner misses); its summary."""
    result = subprocess.run(
        [sys.executable, '-m', 'pdf_planner.runner', '--scenario', str(scenario), '--out',
         str(out), '--step-deadline', '30', *options],
        capture_output=True, text=True, timeout=300,
        env={**os.environ, 'XDG_CACHE_HOME': str(cache)})
    assert result.returncode == 0, result.stdout + result.stderr
    return json.loads((out / 'summary.json').read_text(encoding='utf-8'))


def test_trajectories_do_not_depend_on_the_process_layout(tmp_path):
    """Planners in the simulator's process (the default), one process each, or in groups."""
    scenario = small_scenario(tmp_path, auv_count=AUV_COUNT, end_s=600.0,
                              track_detection={'grid_cells': [32, 32]})
    summaries = {layout: run_runner(scenario, tmp_path / f'run_{layout}', tmp_path / 'cache',
                                    '--planners-per-process', layout, '--no-record')
                 for layout in ('simulator', '1', '2')}
    hosted = summaries['simulator']
    assert hosted['completed'] and hosted['simulated_s'] == 600.0
    assert min(hosted['energy_per_auv']) > 0.0
    for layout in ('1', '2'):
        for key in ('energy_per_auv', 'min_auv_separation_m', 'active_at_end'):
            assert summaries[layout][key] == hosted[key], (layout, key)


def recorded_commands(bag: Path) -> dict[str, list[tuple]]:
    """The values of every heading command and fleet state in a bag, by topic, as (step, the
    message's values with its arrays as bytes) in step order."""
    found: dict[str, list[tuple]] = {}
    for message in iter_raw_messages(bag):
        if message.topic == topics.FLEET_STATE:
            values = decode_fleet_state(message.data)
            step = values.step
        elif message.topic.endswith(topics.HEADING_COMMAND):
            values = HEADING_LAYOUT.decode(message.data)
            step = values[HEADING_LAYOUT.index('step')]
        else:
            continue
        found.setdefault(message.topic, []).append((step, tuple(
            value.tobytes() if isinstance(value, np.ndarray) else value for value in values)))
    return {topic: sorted(rows) for topic, rows in found.items()}


def test_the_bag_holds_the_same_states_and_commands_in_every_layout(tmp_path):
    """The commands of the planners in the simulator's process reach the bag through one batch
    a step, on their own topics, as those of planner processes do through theirs."""
    end_s = 120.0
    scenario = small_scenario(tmp_path, auv_count=AUV_COUNT, end_s=end_s,
                              track_detection={'grid_cells': [32, 32]})
    bags = {}
    for layout in ('simulator', '1'):
        summary = run_runner(scenario, tmp_path / f'run_{layout}', tmp_path / 'cache',
                             '--planners-per-process', layout)
        bags[layout] = recorded_commands(Path(summary['bag']))
    hosted, separate = bags['simulator'], bags['1']
    assert topics.HEADING_COMMANDS not in hosted
    steps = int(end_s) + 1                          # 0 to the last, answered too
    assert [step for step, _ in hosted[topics.FLEET_STATE]] == list(range(steps))
    for auv in range(AUV_COUNT):
        topic = f'{topics.auv_namespace(auv)}/{topics.HEADING_COMMAND}'
        assert [step for step, _ in hosted[topic]] == list(range(steps)), topic
    assert hosted.keys() == separate.keys()
    for topic in hosted:
        assert hosted[topic] == separate[topic], topic
