"""Same scenario and seed, different scheduling or planner processes: the same trajectories,
bit for bit."""
from __future__ import annotations

import numpy as np
import rclpy
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.parameter import Parameter

from mission_fixtures import small_scenario
from pdf_planner.nodes import topics
from pdf_planner.nodes.current_field import CurrentFieldNode
from pdf_planner.nodes.mixture_optimizer import MixtureOptimizerNode
from pdf_planner.nodes.planner import PlannerNode
from pdf_planner.nodes.planner_group import create_group
from pdf_planner.nodes.simulator import SimulatorNode
from pdf_planner_msgs.msg import FleetState
from ros_helpers import ros_context, spin_until

AUV_COUNT = 3


def run_loop(scenario, cache_dir, executor_class, *, grouped: bool = False) -> np.ndarray:
    """Run the closed loop in one process on executor_class, the planners as one planner_group
    if grouped; return (steps, AUVs, 2) positions."""
    states: list[FleetState] = []
    with ros_context() as context:
        common = [Parameter('scenario', value=str(scenario))]
        nodes = [
            CurrentFieldNode(context=context, parameter_overrides=common + [
                Parameter('cache_dir', value=str(cache_dir))]),
            MixtureOptimizerNode(context=context, parameter_overrides=common),
            *(create_group(context, common + [
                Parameter('auv_ids', value=list(range(AUV_COUNT)))]) if grouped else
              [PlannerNode(context=context, namespace=topics.auv_namespace(auv),
                           parameter_overrides=common + [Parameter('auv_id', value=auv)])
               for auv in range(AUV_COUNT)])]
        simulator = SimulatorNode(context=context, parameter_overrides=common + [
            Parameter('step_deadline_s', value=30.0)])
        listener = rclpy.create_node('trajectory_listener', context=context)
        listener.create_subscription(FleetState, topics.FLEET_STATE, states.append,
                                     topics.STEPPED)
        executor = executor_class(context=context)
        for node in [*nodes, simulator, listener]:
            executor.add_node(node)
        try:
            # one reader of the fleet state per planner process (and the listener)
            assert spin_until(executor, lambda: simulator.fleet_publisher.get_subscription_count()
                              == (1 if grouped else AUV_COUNT) + 1, timeout_s=10.0)
            assert spin_until(executor, lambda: simulator.finished, timeout_s=120.0)
            assert spin_until(executor, lambda: len(states) == simulator.step_index + 1,
                              timeout_s=10.0)
        finally:
            executor.shutdown()
            for node in [*nodes, simulator, listener]:
                node.destroy_node()
    assert not simulator.barrier.stale.any()
    return np.array([np.column_stack([state.x, state.y]) for state in states])


def test_trajectories_do_not_depend_on_the_executor(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=AUV_COUNT, end_s=240.0,
                              track_detection={'grid_cells': [32, 32]})
    single = run_loop(scenario, tmp_path / 'cache', SingleThreadedExecutor)
    multi = run_loop(scenario, tmp_path / 'cache', MultiThreadedExecutor)
    grouped = run_loop(scenario, tmp_path / 'cache', SingleThreadedExecutor, grouped=True)
    assert single.shape == (241, AUV_COUNT, 2)
    assert np.all(np.hypot(*(single[-1] - single[0]).T) > 200.0)
    np.testing.assert_array_equal(single, multi)
    np.testing.assert_array_equal(single, grouped)
