"""planner node on a real rclpy executor: a HeadingCommand per step, bad input dropped."""
from __future__ import annotations

import math
import re
from contextlib import contextmanager

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rclpy.task import Future

from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.ocean.windows import CurrentCacheSettings, plan_window
from pdf_planner.core.scenario import ScenarioError
from pdf_planner.nodes import topics
from pdf_planner.msgs.heading import encode_command
from pdf_planner.msgs.mixture import encode_mixture
from pdf_planner.nodes.planner import GRAPH_LOOK_PERIOD_S, PlannerNode
from pdf_planner.nodes.planner_group import create_group
from pdf_planner_msgs.msg import (GaussianMixture as GaussianMixtureMsg, HeadingCommand,
                                  ObstacleDetection, ObstacleMap)
from interface_samples import fleet_state
from mission_fixtures import small_scenario
from planner_harness import CURRENT_MPS, POSITIONS, SCENARIO, Harness
from ros_helpers import ros_context, spin_until, spinning

EAST_BLOCK = [(10000.0, 7000.0), (12000.0, 7000.0), (12000.0, 9000.0), (10000.0, 9000.0)]
NORTH_BLOCK = [(7000.0, 10000.0), (9000.0, 10000.0), (9000.0, 11000.0), (7000.0, 11000.0)]


def obstacle_map(*blocks, stamp_s: int = 0) -> ObstacleMap:
    return ObstacleMap(stamp=Time(sec=stamp_s), obstacles=[
        ObstacleDetection(stamp=Time(sec=stamp_s), obstacle_id=index, detected_by_auv_id=0,
                          vertices_x=[float(v[0]) for v in block],
                          vertices_y=[float(v[1]) for v in block])
        for index, block in enumerate(blocks)])


def pdf_msg() -> GaussianMixtureMsg:
    mixture = MixtureSchedule.from_scenario(SCENARIO).at(0.0)
    return encode_mixture(mixture, time_s=0.0, valid_until_s=600.0, stamp=Time(sec=0))


def make_planner(context, **overrides) -> PlannerNode:
    parameters = [Parameter('auv_id', value=0)]
    parameters += [Parameter(name, value=value) for name, value in overrides.items()]
    return PlannerNode(context=context, namespace=topics.auv_namespace(0),
                       parameter_overrides=parameters)


@contextmanager
def running_planner(**overrides):
    """A planner (parameters overridden) and its harness on one executor, matched, with the
    current service up if the planner needs it."""
    with ros_context() as context:
        harness = Harness(context)
        planner = make_planner(context, **overrides)
        with spinning(context, harness, planner) as executor:
            assert spin_until(executor, lambda: harness.fleet.get_subscription_count() > 0 and (
                not planner.needs_current or planner.inputs.client.service_is_ready()), 10.0)
            yield context, harness, planner, executor


def test_a_heading_per_step_with_every_term_and_bad_input_dropped():
    with running_planner() as (_, harness, planner, executor):
        harness.pdf.publish(pdf_msg())
        harness.obstacles.publish(obstacle_map(EAST_BLOCK))
        for step in range(4):
            harness.publish_step(step, obstacles_known=1)
        assert spin_until(executor, lambda: len(harness.headings) == 4, 20.0)
        assert [h.step for h in harness.headings] == [0, 1, 2, 3]
        first = harness.headings[0]
        assert first.auv_id == 0 and first.speed_mps == pytest.approx(2.0)
        # the first step waited for the current: the flow term is -w_E v / (V r)
        assert first.flow_gradient_x == pytest.approx(-CURRENT_MPS[0] / (2.0 * 5000.0))
        assert first.flow_gradient_y == pytest.approx(-CURRENT_MPS[1] / (2.0 * 5000.0))
        assert first.obstacle_gradient_x > 0.0        # the block 2 km east pushes west
        assert math.hypot(first.attraction_gradient_x, first.attraction_gradient_y) > 0.0
        assert math.hypot(first.repulsion_gradient_x, first.repulsion_gradient_y) > 0.0
        total = np.array([first.attraction_gradient_x + first.obstacle_gradient_x
                          + first.repulsion_gradient_x + first.flow_gradient_x,
                          first.attraction_gradient_y + first.obstacle_gradient_y
                          + first.repulsion_gradient_y + first.flow_gradient_y])
        np.testing.assert_allclose([first.gradient_x, first.gradient_y], total)
        assert first.heading_rad == pytest.approx(math.atan2(-total[1], -total[0]))
        assert harness.queries == 1                   # one window for the first 600 s

        dropped = planner.dropped
        harness.publish_step(4, obstacles_known=1, own=(math.nan, 8000.0))
        bad_pdf = pdf_msg()
        bad_pdf.weights[0] = math.nan
        harness.pdf.publish(bad_pdf)
        harness.obstacles.publish(obstacle_map([(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]))
        harness.publish_step(5, obstacles_known=1, extra=[(99, 9000.0, 8000.0)])
        harness.publish_step(6, obstacles_known=1)
        assert spin_until(executor, lambda: len(harness.headings) == 5
                          and planner.dropped >= dropped + 4, 20.0)
        answer = harness.headings[-1]
        assert answer.step == 6       # step 4 (NaN own state), 5 (an unknown AUV) refused
        assert answer.obstacle_gradient_x > 0.0       # the degenerate map kept the block
        assert answer.attraction_gradient_x != 0.0    # the last good PDF is still used

        # step 7 needs two obstacles: it is answered only with the fuller map
        harness.publish_step(7, obstacles_known=2)
        harness.obstacles.publish(obstacle_map(EAST_BLOCK, NORTH_BLOCK, stamp_s=7))
        assert spin_until(executor, lambda: len(harness.headings) == 6, 20.0)
        assert harness.headings[-1].step == 7
        assert harness.headings[-1].obstacle_gradient_y > 0.0   # the north block counts


@contextmanager
def pdf_only_planner():
    """A planner with w_E = 0 (no current service needed) and its harness, the PDF published."""
    with running_planner(energy_weight=0.0) as (context, harness, _, executor):
        harness.pdf.publish(pdf_msg())
        yield context, harness, executor


def test_pdf_only_planner_needs_no_current_service_and_bad_auv_id_is_refused():
    with pdf_only_planner() as (context, harness, executor):
        harness.obstacles.publish(obstacle_map())
        harness.publish_step(0, obstacles_known=0)
        assert spin_until(executor, lambda: len(harness.headings) == 1, 20.0)
        heading = harness.headings[0]
        assert heading.flow_gradient_x == 0.0 and heading.flow_gradient_y == 0.0
        assert harness.queries == 0
        with pytest.raises(ScenarioError, match='auv_id'):
            PlannerNode(context=context, parameter_overrides=[Parameter('auv_id', value=12)])


def test_a_step_stuck_without_its_inputs_says_what_it_waits_for(capfd):
    with running_planner(energy_weight=0.0) as (_, harness, _, executor):
        assert spin_until(executor, lambda: harness.pdf.get_subscription_count() > 0   # the
                          and harness.obstacles.get_subscription_count() > 0)  # line names them
        harness.publish_step(0, obstacles_known=1)      # no PDF, no obstacle map yet
        assert not spin_until(executor, lambda: harness.headings, 3.0)
        harness.pdf.publish(pdf_msg())
        harness.obstacles.publish(obstacle_map(EAST_BLOCK))
        assert spin_until(executor, lambda: len(harness.headings) == 1, 10.0)
    log = capfd.readouterr().err
    assert re.search(r'step 0 has waited [2-9]\.\d s for', log), log
    # publishers: the harness's, and any a node of an earlier test left on the domain
    assert re.search(r'/goal_pdf \(snapshots held: 0, publishers: [1-9]\d*\)', log), log
    assert re.search(r'/obstacles \(0 of 1 obstacles, publishers: [1-9]\d*\)', log), log


def test_a_planner_whose_auv_is_inactive_answers_speed_0_without_asking_for_current():
    with running_planner() as (_, harness, planner, executor):
        harness.pdf.publish(pdf_msg())
        harness.obstacles.publish(obstacle_map())
        harness.publish_step(0, obstacles_known=0)
        assert spin_until(executor, lambda: len(harness.headings) == 1, 20.0)
        assert harness.queries == 1
        rows = [(0, -500.0, 8000.0), (1, 30000.0, 40000.0)]       # AUV 0 has left W
        for step in (1, 2):
            harness.fleet.publish(fleet_state(step, rows, active=False))
        assert spin_until(executor, lambda: len(harness.headings) == 3, 10.0)
        assert not spin_until(executor, lambda: harness.queries > 1, 1.0)
    assert planner.out_of_mission
    assert [(h.step, h.speed_mps) for h in harness.headings[1:]] == [(1, 0.0), (2, 0.0)]
    assert harness.headings[2].heading_rad == harness.headings[0].heading_rad


def test_a_stale_peer_still_repels_but_no_longer_covers_its_area(tmp_path):
    """Eq. 14 cuts a steered peer's FOV out of the PDF; a stale one's area is free to take
    (eq. 15 alone: no far field pulls inside the cut-out)."""
    own, peer = (30000.0, 40000.0), (32000.0, 40000.0)       # 2 km apart, inside r = 5 km
    scenario = small_scenario(tmp_path, auv_count=len(POSITIONS), end_s=SCENARIO.time.end_s,
                              planner={'attraction': 'paper'})
    with running_planner(energy_weight=0.0, scenario=str(scenario)) as (_, harness, _planner,
                                                                        executor):
        harness.pdf.publish(pdf_msg())
        for step, stale in enumerate([(), (), (1,), ()]):
            harness.fleet.publish(fleet_state(step, [(0, *own), (1, *peer)], stale=stale))
        assert spin_until(executor, lambda: len(harness.headings) == 4, 20.0)
    steered, _, unsteered, steered_again = harness.headings
    for heading in (steered, steered_again):
        assert (heading.attraction_gradient_x, heading.attraction_gradient_y) == (0.0, 0.0)
    assert math.hypot(unsteered.attraction_gradient_x, unsteered.attraction_gradient_y) > 0.0
    for heading in (steered, unsteered, steered_again):
        assert heading.repulsion_gradient_x > 0.0        # pushed west, away from the peer
        assert heading.repulsion_gradient_x == steered.repulsion_gradient_x


def test_the_planners_of_a_fleet_agree_on_the_goals_and_a_stale_auv_gets_none():
    """The goals attraction: each planner picks and assigns the goals alone, from the same
    FleetState and snapshot, so that they agree without a message of their own; a planner the
    simulator marked stale is left out by the others (it still counts itself)."""
    with ros_context() as context:
        harness = Harness(context)
        planners = [PlannerNode(context=context, namespace=topics.auv_namespace(auv),
                                parameter_overrides=[Parameter('auv_id', value=auv),
                                                     Parameter('energy_weight', value=0.0)])
                    for auv in range(3)]
        assert all(planner.planner.goals is not None for planner in planners)
        with spinning(context, harness, *planners) as executor:
            assert spin_until(executor,
                              lambda: harness.fleet.get_subscription_count() == 3, 10.0)
            harness.pdf.publish(pdf_msg())
            harness.obstacles.publish(obstacle_map())
            harness.publish_step(0, obstacles_known=0)
            assert spin_until(executor, lambda: all(p.answered == 1 for p in planners), 10.0)
            first = [dict(p.planner.goals.goal_by_id) for p in planners]
            harness.fleet.publish(fleet_state(1, [(auv, x, y) for auv, (x, y) in
                                                  enumerate(POSITIONS)], stale=(2,)))
            assert spin_until(executor, lambda: all(p.answered == 2 for p in planners), 10.0)
            second = [dict(p.planner.goals.goal_by_id) for p in planners]
    for goals in (first, second[:2]):       # the stale AUV's own planner still counts itself
        assert all(goals[0].keys() == other.keys() for other in goals)
        assert all(np.array_equal(goals[0][auv], other[auv]) for other in goals
                   for auv in goals[0])
    assert sorted(first[0]) == list(range(len(POSITIONS)))
    assert 2 not in second[0] and len(second[0]) == len(POSITIONS) - 1
    assert 2 in second[2]
    assert len({tuple(goal) for goal in first[0].values()}) == len(POSITIONS)


def test_one_hostile_fleet_state_cannot_stop_a_planner():
    """A state with a NaN row and a step far ahead (anyone on the domain can send it) is
    refused as a whole, so the real steps after it are still answered; nor is a step stamped
    at another time, or one beyond the mission's last, taken."""
    with pdf_only_planner() as (_, harness, executor):
        harness.obstacles.publish(obstacle_map())
        harness.publish_step(0, obstacles_known=0)
        assert spin_until(executor, lambda: len(harness.headings) == 1, 20.0)
        hostile = fleet_state(1_000_000_005, [(0, 8000.0, 8000.0), (1, math.nan, 0.0)])
        harness.fleet.publish(hostile)
        beyond = fleet_state(32401, [(auv, x, y) for auv, (x, y) in enumerate(POSITIONS)])
        harness.fleet.publish(beyond)
        mistimed = fleet_state(2, [(auv, x, y) for auv, (x, y) in enumerate(POSITIONS)])
        mistimed.stamp.sec = 5000
        harness.fleet.publish(mistimed)
        for step in (1, 2, 3):
            harness.publish_step(step, obstacles_known=0)
        assert spin_until(executor, lambda: len(harness.headings) == 4, 20.0)
    assert [heading.step for heading in harness.headings] == [0, 1, 2, 3]


def test_a_restarted_simulator_is_followed_from_its_step_0():
    with pdf_only_planner() as (_, harness, executor):
        harness.obstacles.publish(obstacle_map(EAST_BLOCK))
        for step in range(3):
            harness.publish_step(step, obstacles_known=1)
        assert spin_until(executor, lambda: len(harness.headings) == 3, 20.0)
        harness.obstacles.publish(obstacle_map())       # the new simulator knows none yet
        harness.publish_step(1, obstacles_known=0)      # out of order: refused
        harness.publish_step(0, obstacles_known=0)      # step 0 again: a new mission
        harness.publish_step(1, obstacles_known=0)
        assert spin_until(executor, lambda: len(harness.headings) == 5, 20.0)
    assert [heading.step for heading in harness.headings] == [0, 1, 2, 0, 1]
    assert harness.headings[0].obstacle_gradient_x > 0.0
    assert harness.headings[3].obstacle_gradient_x == 0.0   # the old mission's block forgotten


def test_steps_that_never_arrived_are_named_and_the_rest_answered(capfd):
    """A reader more than its history behind loses the oldest steps (a replay faster than its
    planner): the planner says which, and answers those that came."""
    with pdf_only_planner() as (_, harness, executor):
        harness.obstacles.publish(obstacle_map())
        for step in (0, 1, 4, 5):
            harness.publish_step(step, obstacles_known=0)
        assert spin_until(executor, lambda: len(harness.headings) == 4, 20.0)
        harness.publish_step(0, obstacles_known=0)      # a new mission: no gap to tell
        assert spin_until(executor, lambda: len(harness.headings) == 5, 20.0)
    assert [heading.step for heading in harness.headings] == [0, 1, 4, 5, 0]
    log = capfd.readouterr().err
    assert re.findall(r'steps (\d+)-(\d+) of /fleet_state never arrived', log) == [('2', '3')], log


def test_the_planners_of_a_process_share_one_client_that_looks_for_the_service_once_a_period(
        monkeypatch):
    """A response reaches every client of the process, and the graph lookup costs time that
    grows with the graph: the planners of a process share one client, and with every planner
    asking at a window's start, one look stands for all of them for GRAPH_LOOK_PERIOD_S."""
    with ros_context() as context:
        group = create_group(context, [Parameter('auv_ids', value=[0, 1, 2])],
                             fleet_topic=False)
        planners = group[1:]
        inputs = planners[0].inputs
        assert all(planner.inputs is inputs for planner in planners)
        assert [planner.get_client_names_and_types_by_node(planner.get_name(),
                                                           planner.get_namespace())
                for planner in planners] == [[]] * 3
        assert [len(list(node.timers)) for node in group] == [1, 0, 0, 0]   # one retry timer
        now_s, looks, ready = [100.0], [], [False]
        inputs.service_ready.clock = lambda: now_s[0]
        monkeypatch.setattr(inputs.client, 'service_is_ready',
                            lambda: looks.append(now_s[0]) or ready[0])
        sent = []
        monkeypatch.setattr(inputs.client, 'call_async', lambda request: sent.append(request)
                            or Future())
        plan = plan_window(0, np.array([5000.0, 5000.0]), 0.0, start_s=0.0,
                           settings=CurrentCacheSettings(), speed_mps=2.0, roi=SCENARIO.roi)
        assert [planner.send(plan) for planner in planners] == [False] * 3
        assert looks == [100.0] and not sent
        now_s[0] += 0.5 * GRAPH_LOOK_PERIOD_S
        ready[0] = True
        assert not planners[0].send(plan) and looks == [100.0]
        now_s[0] += GRAPH_LOOK_PERIOD_S
        assert [planner.send(plan) for planner in planners] == [True] * 3
        assert looks == [100.0, now_s[0]] and len(sent) == 3
        for node in group:
            node.destroy_node()


def test_the_commands_of_a_step_reach_the_readers_of_the_process_together():
    """A simulator hosting the planners takes a step's commands in one call, once all have
    answered; a step that waited for its inputs is handed on when each planner answers it."""
    with ros_context() as context:
        harness = Harness(context)
        group = create_group(context, [Parameter('auv_ids', value=[2, 0, 1]),
                                       Parameter('energy_weight', value=0.0)])
        handed: list[list] = []
        group[1].inputs.outbox.readers.append(handed.append)
        with spinning(context, harness, *group) as executor:
            assert spin_until(executor, lambda: harness.fleet.get_subscription_count() > 0
                              and harness.obstacles.get_subscription_count() > 0)
            harness.obstacles.publish(obstacle_map())
            harness.publish_step(0, obstacles_known=0)       # no goal PDF yet: they wait
            assert not spin_until(executor, lambda: handed, 1.0)
            harness.pdf.publish(pdf_msg())
            assert spin_until(executor, lambda: len(handed) == 3, 20.0)
            harness.publish_step(1, obstacles_known=0)
            assert spin_until(executor, lambda: len(handed) == 4, 20.0)
            assert spin_until(executor, lambda: len(harness.headings) == 2, 20.0)
    assert [[(auv_id, step) for auv_id, step, *_ in given] for given in handed] == [
        [(2, 0)], [(0, 0)], [(1, 0)], [(2, 1), (0, 1), (1, 1)]]
    published = {heading.step: heading for heading in harness.headings}   # AUV 0 has a reader
    for given in handed:
        for auv_id, step, heading_rad, speed_mps, values in given:
            command = deserialize_message(encode_command(values), HeadingCommand)
            assert (command.auv_id, command.step) == (auv_id, step)
            assert (command.heading_rad, command.speed_mps) == (heading_rad, speed_mps)
            if auv_id == 0:
                assert command == published[step]
