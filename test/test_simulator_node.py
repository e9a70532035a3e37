"""The simulator node in the loop with in-test planners: lockstep, stale planners, eq. 3."""
from __future__ import annotations

import json
import math
import os
import time

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock

from mission_fixtures import small_scenario
from pdf_planner.bag.feed import FeedReceiver
from pdf_planner.core.vehicle.deployment import Deployment
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.scenario import ScenarioError, load_scenario
from pdf_planner.nodes import topics
from pdf_planner.msgs.mixture import encode_mixture
from pdf_planner.nodes.simulator import SimulatorNode, create_simulator
from pdf_planner_msgs.msg import (CollisionEvent, CurrentModelInfo, FleetState, GaussianMixture,
                                  HeadingCommand, ObstacleMap)
from ros_helpers import ros_context, spin_until, spinning


class FakePlanners(Node):
    """Answers every FleetState with a fixed course for each AUV, unless told to stay silent."""

    def __init__(self, *, context, courses: list[float]):
        super().__init__('fake_planners', context=context)
        self.courses = courses
        self.silent: set[int] = set()
        self.silent_at_step: int | None = None    # no AUV's answer to that step
        self.garbage_at_step: int | None = None   # sends a malformed payload first then
        self.states: list[FleetState] = []
        self.obstacle_maps: list[ObstacleMap] = []
        self.collisions: list[CollisionEvent] = []
        self.clock_s: list[float] = []     # /clock over DDS
        self.publishers_by_auv = [
            self.create_publisher(HeadingCommand,
                                  f'{topics.auv_namespace(auv_id)}/{topics.HEADING_COMMAND}',
                                  topics.STEPPED)
            for auv_id in range(len(courses))]
        self.create_subscription(FleetState, topics.FLEET_STATE, self.on_state, topics.STEPPED)
        self.create_subscription(ObstacleMap, topics.OBSTACLES, self.obstacle_maps.append,
                                 topics.LATCHED)
        self.create_subscription(CollisionEvent, topics.COLLISIONS, self.collisions.append,
                                 topics.STEPPED)
        self.create_subscription(Clock, topics.CLOCK, lambda msg: self.clock_s.append(
            msg.clock.sec + msg.clock.nanosec * 1e-9), topics.CLOCK_PUBLISHER)

    def on_state(self, state: FleetState) -> None:
        self.states.append(state)
        for auv_id, publisher in enumerate(self.publishers_by_auv):
            if state.step == self.garbage_at_step:
                publisher.publish(b'\x00\x01\x00\x00not a command')
            if auv_id not in self.silent and state.step != self.silent_at_step:
                publisher.publish(HeadingCommand(stamp=state.stamp, auv_id=auv_id,
                                                 step=state.step,
                                                 heading_rad=self.courses[auv_id],
                                                 speed_mps=2.0))


def simulator(context, scenario, summary_path, **overrides) -> SimulatorNode:
    parameters = {'scenario': str(scenario), 'wait_for_inputs': False,
                  'summary_path': str(summary_path), 'step_deadline_s': 0.5,
                  'progress_period_s': 1.0, **overrides}
    return SimulatorNode(context=context, parameter_overrides=[
        Parameter(name, value=value) for name, value in parameters.items()])


def test_every_step_is_published_and_energy_matches_eq_3(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=3, end_s=120.0)
    summary_path = tmp_path / 'summary.json'
    with ros_context() as context:
        planners = FakePlanners(context=context, courses=[0.0, math.pi / 2, -math.pi / 4])
        sim = simulator(context, scenario, summary_path)
        with spinning(context, planners, sim) as executor:
            assert spin_until(executor, lambda: sim.finished, timeout_s=60.0)
            assert spin_until(executor, lambda: len(planners.states) == 121, timeout_s=10.0)
            assert spin_until(executor, lambda: planners.clock_s[-1:] == [120.0], 10.0)
    steps = [state.step for state in planners.states]
    assert steps == list(range(121))
    told = [time_s for index, time_s in enumerate(planners.clock_s)     # a step waited at
            if not index or time_s != planners.clock_s[index - 1]]       # may repeat its own
    assert told[-121:] == [float(step) for step in range(121)]          # no feed: each step's
    for state in planners.states:
        assert list(state.auv_id) == [0, 1, 2]
        assert state.stamp.sec == state.step
    final = planners.states[-1]
    first = planners.states[0]
    travelled = math.hypot(final.x[1] - first.x[1], final.y[1] - first.y[1])
    assert 150.0 < travelled < 260.0
    for auv_id in range(3):
        surge = np.array([state.surge_velocity[auv_id] for state in planners.states])
        sway = np.array([state.sway_velocity[auv_id] for state in planners.states])
        recomputed = float(np.sum(surge[1:] ** 2 + sway[1:] ** 2) * 1.0)
        assert final.energy[auv_id] > 0.0
        assert math.isclose(final.energy[auv_id], recomputed, rel_tol=0.03), auv_id
    summary = json.loads(summary_path.read_text(encoding='utf-8'))
    assert summary['simulated_s'] == 120.0
    assert summary['collision_count'] == 0
    np.testing.assert_allclose(summary['energy_per_auv'], final.energy)


def test_a_malformed_heading_payload_is_dropped_and_the_mission_goes_on(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=2, end_s=20.0)
    with ros_context() as context:
        planners = FakePlanners(context=context, courses=[0.0, 1.0])
        planners.garbage_at_step = 5
        sim = simulator(context, scenario, tmp_path / 'summary.json')
        with spinning(context, planners, sim) as executor:
            assert spin_until(executor, lambda: sim.finished, timeout_s=60.0)
            assert spin_until(executor, lambda: len(planners.states) == 21, timeout_s=10.0)
    assert [state.step for state in planners.states] == list(range(21))
    assert not any(any(state.stale) for state in planners.states)


def test_with_a_step_feed_the_simulator_starts_once_it_is_connected_and_feeds_every_step(
        tmp_path):
    scenario = small_scenario(tmp_path, auv_count=2, end_s=20.0)
    name = f'pdf_planner_test_{os.getpid()}_simulator_feed'
    with ros_context() as context:
        planners = FakePlanners(context=context, courses=[0.0, 1.0])
        sim = simulator(context, scenario, tmp_path / 'summary.json', step_feed=name,
                        min_fleet_subscribers=1)
        fed: list[tuple[str, bytes]] = []
        with spinning(context, planners, sim) as executor:
            assert spin_until(executor, lambda: sim.readers[topics.FLEET_STATE] == 1, 10.0)
            assert not spin_until(executor, lambda: sim.started, timeout_s=1.0)  # no recorder
            receiver = FeedReceiver(name, topics.STEP_FEED_TOPICS)
            assert spin_until(executor, lambda: fed.extend(receiver.receive()) or receiver.ended,
                              timeout_s=60.0)
            assert sim.concluded
            assert spin_until(executor, lambda: len(planners.states) == 21, timeout_s=10.0)
        receiver.close()
    clocks = [deserialize_message(data, Clock) for topic, data in fed if topic == topics.CLOCK]
    assert [clock.clock.sec for clock in clocks] == [0] + list(range(21))  # placed, then steps
    fed_states = [deserialize_message(data, FleetState)
                  for topic, data in fed if topic == topics.FLEET_STATE]
    assert [state.step for state in fed_states] == list(range(21))
    assert [(state.step, list(state.x)) for state in planners.states] == [   # as DDS had them
        (state.step, list(state.x)) for state in fed_states]
    assert not any(topic == topics.HEADING_COMMANDS for topic, _ in fed)   # no hosted planner


def test_the_simulator_starts_once_every_planners_commands_have_their_recorder(tmp_path):
    """A recorder finds a planner's topic in the graph, possibly after the simulator matched
    it: min_command_subscribers holds step 0 until each topic has that reader too."""
    scenario = small_scenario(tmp_path, auv_count=2, end_s=10.0)
    with ros_context() as context:
        planners = FakePlanners(context=context, courses=[0.0, 1.0])
        sim = simulator(context, scenario, tmp_path / 'summary.json', min_command_subscribers=1)
        recorder = Node('command_recorder', context=context)
        with spinning(context, planners, sim, recorder) as executor:
            assert spin_until(executor, lambda: sim.planners_present() == 2, 10.0)
            recorder.create_subscription(HeadingCommand, f'/auv_0/{topics.HEADING_COMMAND}',
                                         lambda msg: None, topics.STEPPED)
            assert not spin_until(executor, lambda: sim.started, timeout_s=1.0)  # AUV 1's: none
            recorder.create_subscription(HeadingCommand, f'/auv_1/{topics.HEADING_COMMAND}',
                                         lambda msg: None, topics.STEPPED)
            assert spin_until(executor, lambda: sim.finished, timeout_s=30.0)


def test_with_a_step_feed_dds_has_a_thinned_clock_that_still_shows_a_step_waited_at(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=2, end_s=40.0)
    name = f'pdf_planner_test_{os.getpid()}_simulator_clock'
    with ros_context() as context:
        planners = FakePlanners(context=context, courses=[0.0, 1.0])
        planners.silent_at_step = 30        # the lockstep waits there until its deadline
        sim = simulator(context, scenario, tmp_path / 'summary.json', step_feed=name,
                        min_fleet_subscribers=1, clock_wall_period_s=0.2)
        receiver = FeedReceiver(name, topics.STEP_FEED_TOPICS)
        fed: list[tuple[str, bytes]] = []
        with spinning(context, planners, sim) as executor:
            assert spin_until(executor, lambda: fed.extend(receiver.receive()) or receiver.ended,
                              timeout_s=60.0)
            assert spin_until(executor, lambda: planners.clock_s[-1:] == [40.0], timeout_s=10.0)
        receiver.close()
    fed_clocks = [deserialize_message(data, Clock) for topic, data in fed if topic == topics.CLOCK]
    assert [clock.clock.sec for clock in fed_clocks] == [0] + list(range(41))   # the bag: all
    assert 30.0 in planners.clock_s                 # published while the step waited
    assert len(planners.clock_s) < 20               # 42 clocks in about 0.6 s of wall time
    assert planners.clock_s == sorted(planners.clock_s)


def test_a_clock_reader_that_missed_a_steps_clock_gets_it_while_the_lockstep_waits(tmp_path):
    """/clock is volatile: a reader matched after a step's /clock went out (a mixture optimizer
    discovered late) still learns that time while the lockstep waits there, as the optimizer
    must to publish the snapshot the step may wait for."""
    scenario = small_scenario(tmp_path, auv_count=2, end_s=40.0)
    with ros_context() as context:
        planners = FakePlanners(context=context, courses=[0.0, 1.0])
        planners.silent_at_step = 10        # the lockstep waits there until its deadline
        sim = simulator(context, scenario, tmp_path / 'summary.json', step_deadline_s=5.0)
        late = Node('late_clock_reader', context=context)
        heard: list[int] = []
        with spinning(context, planners, sim, late) as executor:
            assert spin_until(executor, lambda: 10.0 in planners.clock_s, timeout_s=30.0)
            late.create_subscription(Clock, topics.CLOCK,
                                     lambda msg: heard.append(msg.clock.sec),
                                     topics.CLOCK_PUBLISHER)
            assert spin_until(executor, lambda: 10 in heard, timeout_s=3.0), heard
            assert sim.step_index == 10 and not sim.barrier.stale.any()    # still waiting


def test_silent_planner_goes_stale_and_its_auv_keeps_its_command(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=2, end_s=30.0)
    with ros_context() as context:
        planners = FakePlanners(context=context, courses=[0.0, math.pi / 2])
        sim = simulator(context, scenario, tmp_path / 'summary.json')
        with spinning(context, planners, sim) as executor:
            assert spin_until(executor, lambda: len(planners.states) >= 5, timeout_s=20.0)
            planners.silent.add(1)
            assert spin_until(executor, lambda: sim.finished, timeout_s=60.0)
    assert sim.barrier.stale.tolist() == [False, True]
    assert list(planners.states[0].stale) == [False, False]
    assert list(planners.states[-1].stale) == [False, True]          # the planners are told
    summary = json.loads((tmp_path / 'summary.json').read_text(encoding='utf-8'))
    stale_from = next(state.step for state in planners.states if state.stale[1])
    # every step from the one AUV 1 missed to the last was integrated on its last command
    assert summary['unanswered_steps'] == [0, 30 - stale_from + 1]
    last = planners.states[-1]
    assert abs(math.remainder(math.atan2(last.ground_velocity_y[1], last.ground_velocity_x[1])
                              - math.pi / 2, 2 * math.pi)) < 0.2


def test_a_paced_mission_keeps_to_its_real_time_factor_and_still_drops_a_silent_planner(
        tmp_path):
    scenario = small_scenario(tmp_path, auv_count=2, end_s=60.0)
    with ros_context() as context:
        planners = FakePlanners(context=context, courses=[0.0, math.pi / 2])
        sim = simulator(context, scenario, tmp_path / 'summary.json', max_real_time_factor=20.0)
        with spinning(context, planners, sim) as executor:
            assert spin_until(executor, lambda: len(planners.states) >= 20, timeout_s=20.0)
            planners.silent.add(1)
            assert spin_until(executor, lambda: sim.finished, timeout_s=60.0)
            assert spin_until(executor, lambda: len(planners.states) == 61, timeout_s=10.0)
    assert [state.step for state in planners.states] == list(range(61))
    summary = json.loads((tmp_path / 'summary.json').read_text(encoding='utf-8'))
    # 60 steps at 20x real time take 3 s, less the one quick step allowed after the start and
    # after the 0.5 s the mission waited for the silent planner (0.05 s each), plus that wait
    assert 3.2 < summary['wall_s'] < 10.0, summary['wall_s']
    assert summary['real_time_factor'] <= 20.0
    assert sim.barrier.stale.tolist() == [False, True]


def test_a_bad_real_time_factor_is_refused_with_its_name(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=2, end_s=20.0)
    with ros_context() as context:
        with pytest.raises(ScenarioError, match='max_real_time_factor'):
            simulator(context, scenario, tmp_path / 'summary.json', max_real_time_factor=-2.0)


def test_obstacle_is_sensed_once_and_latched(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=1, end_s=20.0,
                              fleet={'initial_positions_m': [[17000.0, 30000.0]]})
    with ros_context() as context:
        planners = FakePlanners(context=context, courses=[0.0])
        sim = simulator(context, scenario, tmp_path / 'summary.json')
        with spinning(context, planners, sim) as executor:
            assert spin_until(executor, lambda: sim.finished, timeout_s=30.0)
            assert spin_until(executor, lambda: any(len(m.obstacles) for m in
                                                    planners.obstacle_maps), timeout_s=5.0)
    detected = planners.obstacle_maps[-1].obstacles
    assert [obstacle.obstacle_id for obstacle in detected] == [0]
    assert detected[0].detected_by_auv_id == 0
    assert len(detected[0].vertices_x) == 4
    assert planners.states[-1].obstacles_known == 1


def test_a_sampled_fleet_is_placed_from_the_first_goal_pdf_snapshot(tmp_path):
    """fleet.initial_positions: sampled (paper Sec. V): the fleet starts where n draws of
    f*(x, t_0) put it, and the mission waits for the snapshot to know where that is."""
    scenario = small_scenario(tmp_path, auv_count=3, end_s=10.0,
                              fleet={'initial_positions': 'sampled'})
    loaded = load_scenario(scenario)
    mixture = MixtureSchedule.from_scenario(loaded).at(0.0)
    with ros_context() as context:
        planners = FakePlanners(context=context, courses=[0.0, 0.0, 0.0])
        sim = simulator(context, scenario, tmp_path / 'summary.json', wait_for_inputs=True)
        inputs = Node('inputs', context=context)
        pdf = inputs.create_publisher(GaussianMixture, topics.GOAL_PDF, topics.LATCHED)
        model = inputs.create_publisher(CurrentModelInfo, topics.CURRENT_MODEL, topics.LATCHED)
        with spinning(context, planners, sim, inputs) as executor:
            assert not spin_until(executor, lambda: bool(planners.states), timeout_s=1.0)
            assert sim.setup is None                     # waiting for f*(x, t_0)
            model.publish(CurrentModelInfo())
            pdf.publish(encode_mixture(mixture, time_s=0.0, valid_until_s=60.0,
                                       stamp=Time(sec=0)))
            assert spin_until(executor, lambda: sim.finished, timeout_s=30.0)
    first = planners.states[0]
    expected = Deployment.from_scenario(loaded).positions(mixture)
    np.testing.assert_array_equal(np.column_stack([first.x, first.y]), expected)
    assert not np.array_equal(expected, loaded.settings.fleet.initial_positions_m)


def test_past_the_startup_timeout_the_inputs_are_still_waited_for(tmp_path):
    """A current model still in training (minutes on a loaded machine) holds step 0 however
    long: a mission begun without it would plan its first steps on a zero current."""
    scenario = small_scenario(tmp_path, auv_count=3, end_s=10.0)
    mixture = MixtureSchedule.from_scenario(load_scenario(scenario)).at(0.0)
    with ros_context() as context:
        planners = FakePlanners(context=context, courses=[0.0, 0.0, 0.0])
        sim = simulator(context, scenario, tmp_path / 'summary.json', wait_for_inputs=True,
                        startup_timeout_s=0.2)
        inputs = Node('inputs', context=context)
        pdf = inputs.create_publisher(GaussianMixture, topics.GOAL_PDF, topics.LATCHED)
        model = inputs.create_publisher(CurrentModelInfo, topics.CURRENT_MODEL, topics.LATCHED)
        pdf.publish(encode_mixture(mixture, time_s=0.0, valid_until_s=60.0, stamp=Time(sec=0)))
        with spinning(context, planners, sim, inputs) as executor:
            assert not spin_until(executor, lambda: sim.started, timeout_s=1.5)
            model.publish(CurrentModelInfo())
            assert spin_until(executor, lambda: sim.finished, timeout_s=30.0)
    assert planners.states[0].step == 0


def test_a_replan_step_waits_for_its_goal_pdf_beyond_the_step_deadline(tmp_path):
    """optimizer.replan_period_s: at a replan step the planners wait, seconds, for the
    goal PDF the optimizer solves again; the simulator marks nobody stale for it, and gives them
    step_deadline_s again once the snapshot of that step's time is out (not one of another)."""
    scenario = small_scenario(tmp_path, auv_count=2, end_s=20.0,
                              optimizer={'reachability': True, 'replan_period_s': 10.0})
    mixture = MixtureSchedule.from_scenario(load_scenario(scenario)).at(10.0)
    with ros_context() as context:
        planners = FakePlanners(context=context, courses=[0.0, 1.0])
        planners.silent_at_step = 10
        sim = simulator(context, scenario, tmp_path / 'summary.json')     # step deadline 0.5 s
        inputs = Node('inputs', context=context)
        pdf = inputs.create_publisher(GaussianMixture, topics.GOAL_PDF, topics.LATCHED)
        with spinning(context, planners, sim, inputs) as executor:
            assert spin_until(executor, lambda: sim.step_index == 10, timeout_s=30.0)
            assert not spin_until(executor, lambda: sim.step_index > 10 or sim.barrier.stale.any(),
                                  timeout_s=1.5)
            pdf.publish(encode_mixture(mixture, time_s=0.0, valid_until_s=60.0,
                                       stamp=Time(sec=0)))
            assert not spin_until(executor, lambda: sim.barrier.stale.any(), timeout_s=1.0)
            pdf.publish(encode_mixture(mixture, time_s=10.0, valid_until_s=70.0,
                                       stamp=Time(sec=10)))
            published_s = time.monotonic()
            assert spin_until(executor, lambda: sim.barrier.stale.all(), timeout_s=5.0)
            assert time.monotonic() - published_s < 3.0
            assert spin_until(executor, lambda: sim.finished, timeout_s=30.0)
    assert [state.step for state in planners.states[:11]] == list(range(11))
    assert not any(any(state.stale) for state in planners.states[:11])


def test_planner_ids_name_distinct_auvs_of_the_fleet(tmp_path):
    scenario = small_scenario(tmp_path, auv_count=3)
    for ids, message in (([0, 0], 'listed twice'), ([1, 5], 'not AUVs of fleet.count = 3')):
        with ros_context() as context, pytest.raises(ScenarioError, match=message):
            create_simulator(context, [Parameter('scenario', value=str(scenario)),
                                       Parameter('planner_ids', value=ids)])
