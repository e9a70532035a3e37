"""Microseconds per planner callback: the fleet's PlannerNodes fed FleetState payloads, no DDS.

Twelve PlannerNode objects (one process, rclpy initialized but nothing spun) answer every step
of the paper's fleet from its CDR payload, as `on_fleet` does in a planner process: decode,
peers, eq. 21-22, the HeadingCommand payload. With --hosted they are one planner group whose
inputs take each step's values as the simulator hosting them hands them over
(`take_fleet_state`, the commands back through its outbox), the default layout's path. Their
commands drive the vehicles, so the states evolve as in a mission. The current comes from
coarse windows over the whole ROI (no service). Prints the median and 10th percentile per AUV
and step, and the total energy (a check that the headings did not change). Usage:
python benchmarks/bench_planner_node.py [--steps 3000] [--hosted]
"""
from __future__ import annotations

import argparse
import time

import numpy as np
import rclpy
from rclpy.parameter import Parameter

from pdf_planner.core.ocean.windows import CurrentWindow
from pdf_planner.core.simulation.mission import MissionSetup
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.scenario import default_scenario_path, load_scenario
from pdf_planner.msgs.fleet import encode_fleet_payload, fleet_payload
from pdf_planner.msgs.heading import decode_heading_command
from pdf_planner.msgs.mixture import encode_mixture
from pdf_planner.msgs.time import stamp_fields_of, stamp_of
from pdf_planner.nodes.planner import PlannerNode
from pdf_planner.nodes.planner_group import create_group
from pdf_planner_msgs.msg import ObstacleMap

GRID_POINTS = 5


class EveryIndex(dict):
    """A planner's `requested` windows: every index counts as asked for (no service here)."""

    def __contains__(self, index: object) -> bool:
        return True


def whole_roi_window(index: int, roi, horizon_s: float) -> CurrentWindow:
    """A random current on a coarse grid over the whole ROI for window `index`."""
    rng = np.random.default_rng(index)
    shape = (2, GRID_POINTS, GRID_POINTS)
    return CurrentWindow(xs=np.linspace(0.0, roi.length_x_m, GRID_POINTS),
                         ys=np.linspace(0.0, roi.length_y_m, GRID_POINTS),
                         ts=np.array([index * horizon_s, (index + 1) * horizon_s]),
                         u=rng.normal(0.0, 0.2, shape), v=rng.normal(0.0, 0.2, shape))


def main() -> None:
    """Build the planners, run the steps, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--steps', type=int, default=3000)
    parser.add_argument('--hosted', action='store_true',
                        help='one planner group, handed each step as a hosting simulator does')
    arguments = parser.parse_args()
    rclpy.init()
    scenario = load_scenario(default_scenario_path())
    setup = MissionSetup.from_scenario(scenario)
    count = setup.auv_count
    sent: list = []
    if arguments.hosted:
        group, *nodes = create_group(parameter_overrides=[
            Parameter('auv_ids', value=list(range(count)))], fleet_topic=False)
        nodes[0].inputs.outbox.readers.append(sent.extend)
    else:
        nodes = [PlannerNode(parameter_overrides=[Parameter('auv_id', value=auv)])
                 for auv in range(count)]
    snapshot = encode_mixture(MixtureSchedule.from_scenario(scenario).at(0.0), time_s=0.0,
                              valid_until_s=1e9, stamp=stamp_of(0.0))
    for node in nodes:
        node.publisher.publish = sent.append
        node.current.requested = EveryIndex()
        node.inputs.on_pdf(snapshot)
        node.inputs.on_obstacles(ObstacleMap(stamp=stamp_of(0.0)))
        horizon_s = node.planner.current.horizon_s
        for index in range(int(scenario.time.end_s // horizon_s) + 1):
            node.current.windows[index] = whole_roi_window(index, scenario.roi, horizon_s)
    courses, speeds = np.zeros(count), np.full(count, setup.speed_mps)
    auv_ids, stale = np.arange(count, dtype=np.uint32), np.zeros(count, dtype=bool)
    per_step = []
    time_s = setup.start_s
    for step in range(arguments.steps):
        sent.clear()
        state = fleet_payload(
            stamp=stamp_fields_of(time_s), step=step, obstacles_known=0, auv_ids=auv_ids,
            fields=setup.dynamics.state_fields(), active=setup.active, stale=stale)
        if arguments.hosted:
            began = time.perf_counter()
            nodes[0].inputs.take_fleet_state(state)
        else:
            data = encode_fleet_payload(state)
            began = time.perf_counter()
            for node in nodes:
                node.inputs.on_fleet(data)
        per_step.append((time.perf_counter() - began) / count)
        if len(sent) != count:
            raise SystemExit(f'step {step}: {len(sent)} of {count} planners answered')
        for command in sent:
            auv, _, course, speed = (command[:4] if arguments.hosted
                                     else decode_heading_command(command))
            courses[auv], speeds[auv] = course, speed
        setup.integrate(course_cmd_rad=courses, speed_cmd_mps=speeds, time_s=time_s,
                        dt_s=scenario.time.step_s)
        time_s += scenario.time.step_s
    microseconds = 1e6 * np.array(per_step)
    print(f'{arguments.steps} steps of {count} planner callbacks: median '
          f'{np.median(microseconds):.1f} us, 10th percentile '
          f'{np.percentile(microseconds, 10):.1f} us per AUV and step')
    print(f'energy total {setup.dynamics.energy.sum():.10g} m^2/s')
    for node in nodes + ([group] if arguments.hosted else []):
        node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
