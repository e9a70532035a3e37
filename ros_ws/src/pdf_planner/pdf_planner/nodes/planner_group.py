"""planner_group node set: the planners of several AUVs in one process, on one executor.

Each planner is its own node in its AUV's namespace (its parameters, its command topic); the
fleet state, the goal PDF and the obstacles come in once per process, on the group's own node
(PlannerInputs), and go to every planner, whose current queries go out through that node's
client of the service.
"""
from __future__ import annotations


from rcl_interfaces.msg import ParameterDescriptor
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from pdf_planner.core.planning.planner import compile_kernels
from pdf_planner.core.scenario import ScenarioError, default_scenario_path, load_scenario
from pdf_planner.nodes import topics
from pdf_planner.nodes.executors import run_nodes
from pdf_planner.nodes.planner import PlannerInputs, PlannerNode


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


def create_group(context: Context | None = None,
                 parameter_overrides: list[Parameter] | None = None, *,
                 fleet_topic: bool = True) -> list[Node]:
    """The group's own node (it holds auv_ids and the inputs) followed by its planners, one
    PlannerNode per id in its /auv_<id> namespace; the other parameters apply to all.
    fleet_topic: whether the group reads /fleet_state (PlannerInputs)."""
    common = list(parameter_overrides or [])
    group = Node('planner_group', context=context, parameter_overrides=common)
    scenario_path = group.declare_parameter(
        'scenario', str(default_scenario_path()),
        ParameterDescriptor(description='path of the scenario YAML')).value
    planners: list[PlannerNode] = []

    def reject(what: str) -> None:
        group.get_logger().warning(f'dropped {what}')

    inputs = PlannerInputs(group, load_scenario(scenario_path), planners=lambda: planners,
                           reject=reject, fleet_topic=fleet_topic)
    planners.extend(
        PlannerNode(context=context, namespace=topics.auv_namespace(auv_id), inputs=inputs,
                    parameter_overrides=[*common, Parameter('auv_id', value=auv_id)])
        for auv_id in group_ids(group))
    group.get_logger().info(f'{len(planners)} planners in this process')
    return [group, *planners]


def create_loaded_group() -> list[Node]:
    """The kernels loaded (compile_kernels), then create_group()."""
    compile_kernels()
    return create_group()


def main(args: list[str] | None = None) -> None:
    """Run the planners of auv_ids until shutdown; exit 1 with the reason for bad input.

    Every `-p name:=value` of the command line (scenario, use_sim_time, the weights) applies to
    each planner; `auv_ids` selects the AUVs, e.g. `planner_group --ros-args -p
    auv_ids:=[0,1,2] -p scenario:=FILE.yaml`.
    """
    run_nodes('planner_group', create_loaded_group, args=args)


if __name__ == '__main__':
    main()
