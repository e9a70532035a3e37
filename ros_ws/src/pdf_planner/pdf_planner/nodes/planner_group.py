"""planner_group node set: the planners of several AUVs in one process, on one executor."""
from __future__ import annotations

import sys

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter

from pdf_planner.core.scenario import ScenarioError
from pdf_planner.nodes import topics
from pdf_planner.nodes.executors import POLL_PERIOD_S, fast_executor
from pdf_planner.nodes.planner import PlannerNode


def group_ids(node: Node) -> list[int]:
    """The validated `auv_ids` parameter of the group's own node (distinct ids, at least one)."""
    auv_ids = list(node.declare_parameter(
        'auv_ids', Parameter.Type.INTEGER_ARRAY,
        ParameterDescriptor(description='ids of the AUVs whose planners run here')).value or [])
    if not auv_ids:
        raise ScenarioError('auv_ids: give at least one AUV id, e.g. -p auv_ids:=[0,1,2]')
    if len(set(auv_ids)) != len(auv_ids):
        raise ScenarioError(f'auv_ids: ids listed twice in {auv_ids}')
    return [int(auv_id) for auv_id in auv_ids]


def create_planners(auv_ids: list[int]) -> list[PlannerNode]:
    """One PlannerNode per id in its /auv_<id> namespace; other parameters are shared."""
    return [PlannerNode(namespace=topics.auv_namespace(auv_id),
                        parameter_overrides=[Parameter('auv_id', value=auv_id)])
            for auv_id in auv_ids]


def main(args: list[str] | None = None) -> None:
    """Run the planners of auv_ids until shutdown; exit 1 with the reason for bad input.

    Every `-p name:=value` of the command line (scenario, use_sim_time, the weights) applies to
    each planner; `auv_ids` selects the AUVs, e.g. `planner_group --ros-args -p
    auv_ids:=[0,1,2] -p scenario:=FILE.yaml`.
    """
    rclpy.init(args=args)
    nodes: list[Node] = []
    executor = None
    try:
        group = Node('planner_group')
        nodes.append(group)
        nodes.extend(create_planners(group_ids(group)))
        group.get_logger().info(f'{len(nodes) - 1} planners in this process')
        executor = fast_executor()
        for node in nodes:
            executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=POLL_PERIOD_S)
    except ScenarioError as error:
        print(f'planner_group: bad input: {error}', file=sys.stderr)
        sys.exit(1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if executor is not None:
            executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
