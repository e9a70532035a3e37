"""planner_group node set: the planners of several AUVs in one process, on one executor."""
from __future__ import annotations


from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from pdf_planner.core.scenario import ScenarioError
from pdf_planner.nodes import topics
from pdf_planner.nodes.executors import run_nodes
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


def create_group() -> list[Node]:
    """The group's own node (it holds auv_ids) followed by its planners."""
    group = Node('planner_group')
    planners = create_planners(group_ids(group))
    group.get_logger().info(f'{len(planners)} planners in this process')
    return [group, *planners]


def main(args: list[str] | None = None) -> None:
    """Run the planners of auv_ids until shutdown; exit 1 with the reason for bad input.

    Every `-p name:=value` of the command line (scenario, use_sim_time, the weights) applies to
    each planner; `auv_ids` selects the AUVs, e.g. `planner_group --ros-args -p
    auv_ids:=[0,1,2] -p scenario:=FILE.yaml`.
    """
    run_nodes('planner_group', create_group, args=args)


if __name__ == '__main__':
    main()
