"""simulator node: owns simulated time, steps every AUV in lockstep with its planner (eqs. 1-3)."""
from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.clock import Clock as SteadyClock, ClockType
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.event_handler import PublisherEventCallbacks, QoSPublisherMatchedInfo
from rclpy.publisher import Publisher
from rosgraph_msgs.msg import Clock

from pdf_planner.bag.feed import FeedSender
from pdf_planner.core.vehicle.deployment import Deployment
from pdf_planner.core.simulation.lockstep import (ACCEPTED, STAMP_TOLERANCE, Answer,
                                                  LockstepBarrier, StepPacer)
from pdf_planner.core.simulation.mission import MissionSetup, MissionStatistics, compile_kernels
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings, replan_times
from pdf_planner.core.planning.planner import compile_kernels as compile_planner_kernels
from pdf_planner.core.scenario import ScenarioError, default_scenario_path, load_scenario
from pdf_planner.core.vehicle.sensing import AUV, BOUNDARY, OBSTACLE
from pdf_planner.support.files import write_json_atomically
from pdf_planner.support.progress import ProgressWriter, progress_line
from pdf_planner.msgs.fleet import FleetPayload, encode_fleet_payload, fleet_payload
from pdf_planner.msgs.heading import decode_heading_command, encode_command_batch
from pdf_planner.msgs.mixture import decode_mixture
from pdf_planner.msgs.time import Stamped, encode_clock, stamp_fields_of, stamp_of
from pdf_planner.nodes import topics
from pdf_planner.nodes.executors import run_nodes
from pdf_planner.nodes.planner import HostedCommand, PlannerNode
from pdf_planner.nodes.planner_group import create_group
from pdf_planner_msgs.msg import (CollisionEvent, CurrentModelInfo, FleetState, GaussianMixture,
                                  HeadingCommand, HeadingCommandBatch, ObstacleDetection,
                                  ObstacleMap)


REPLAN_TIMEOUT_S = 300.0
"""Wall seconds the planners may wait at a replan step (optimizer.replan_period_s) for the goal
PDF the optimizer solves again, before step_deadline_s starts: bounds the wait on an optimizer
that died."""

HAND_OVER_BURST_S = 0.2
"""Longest run of steps handed to this process's planners before the executor gets its turn
[s]: the other callbacks (a stop signal, the goal PDF, the current service) wait at most this
long."""

HAND_OVER_RESUME_S = 0.001
"""The executor's turn after a burst [s], a timer's period: a timer of period 0 fires without
end in rclpy's timer thread until its callback cancels it."""

CLOCK_WALL_PERIOD_S = 0.01
"""[s] The clock_wall_period_s parameter's default: /clock over DDS at 100 Hz of wall time
(about every 15th step of the paper's mission), the step feed carrying every step's to the
bag. A /clock at every step cost the stepping a DDS write to another process and woke the
mixture optimizer's process each time (docs/performance.md)."""

CLOCK_REPEAT_S = 0.1
"""[s] Wall time after which the /clock of a step the lockstep waits at goes out over DDS
again. /clock is volatile: a reader matched after that step's /clock went out (a mixture
optimizer whose subscription the simulator's publisher discovered late) learns nothing of the
time until the next step, and the step may wait for that very reader's answer (the goal-PDF
snapshot the optimizer publishes ahead): seen once as a 120 s wait until the deadline,
every planner then stale for a step and the run no longer the scenario's."""

FEED_BATCH_BYTES = 16384
"""Bytes of step-feed frames gathered while the steps are handed to this process's planners
before they go to the recorder in one send (about 6 steps of the paper's fleet): a send a step
cost the simulator a system call and the recorder a wake-up each. What is gathered is sent as
soon as the hand-over stops (a burst's end, a wait for inputs or answers), so nothing stays
in it while the simulator waits."""

COLLISION_KINDS = {OBSTACLE: CollisionEvent.KIND_OBSTACLE, AUV: CollisionEvent.KIND_VEHICLE,
                   BOUNDARY: CollisionEvent.KIND_BOUNDARY}


class SimulatorNode(Node):
    """Publishes /clock and /fleet_state, waits for every live planner, integrates one step."""

    def __init__(self, **kwargs):
        super().__init__('simulator', **kwargs)
        self.declare_parameter('scenario', str(default_scenario_path()), ParameterDescriptor(
            description='path of the scenario YAML'))
        self.declare_parameter('step_deadline_s', 2.0, ParameterDescriptor(
            description='[s] wall time a planner may take for one step before it is marked stale'))
        self.declare_parameter('max_real_time_factor', 0.0, ParameterDescriptor(
            description='step at most this many times faster than real time, e.g. 1 to watch '
            'live (0: as fast as the planners answer)'))
        self.declare_parameter('startup_timeout_s', 60.0, ParameterDescriptor(
            description='[s] wall time to wait for every planner to appear before starting'))
        self.declare_parameter('wait_for_inputs', True, ParameterDescriptor(
            description='start only once the goal PDF and the current model are published'))
        self.declare_parameter('min_fleet_subscribers', 0, ParameterDescriptor(
            description='start only once /fleet_state has this many subscribers (a recorder '
            'counts), so that no step goes unrecorded'))
        self.declare_parameter('min_command_subscribers', 0, ParameterDescriptor(
            description='start only once the heading-command topic of every planner outside '
            'this process has this many subscribers besides the simulator (a recorder counts), '
            'so that no command goes unrecorded'))
        feed_name = self.declare_parameter('step_feed', '', ParameterDescriptor(
            description=f'hand {", ".join(topics.STEP_FEED_TOPICS)} to the recorder listening '
                        'under this step-feed name (pdf_planner.bag.feed), and start only once '
                        'connected; they are then published only while a reader subscribes '
                        '(/clock at clock_wall_period_s); empty: no feed')).value
        self.clock_wall_period_s = float(self.declare_parameter(
            'clock_wall_period_s', CLOCK_WALL_PERIOD_S, ParameterDescriptor(
                description='[s] with a step feed, the least wall time between two /clock '
                            'messages over DDS (the feed records every step\'s; a step waited '
                            'at goes out too): the clock nodes on simulated time see; 0: every '
                            'step', floating_point_range=[FloatingPointRange(
                                from_value=0.0, to_value=1.0)])).value)
        self.declare_parameter('progress_period_s', 5.0, ParameterDescriptor(
            description='[s] wall time between progress log lines'))
        self.declare_parameter('summary_path', '', ParameterDescriptor(
            description='write summary.json here when the mission ends (empty: do not)'))
        self.declare_parameter('progress_path', '', ParameterDescriptor(
            description='append the progress as JSON lines to this file, the stream the mission '
                        'runner follows (empty: the log only)'))
        hosted = self.declare_parameter(
            'planner_ids', Parameter.Type.INTEGER_ARRAY, ParameterDescriptor(
                description='ids of the AUVs whose planners run in this process, each its own '
                            'node and command topic, stepped without a DDS hop (unset: none)')
        ).value

        scenario = load_scenario(self.get_parameter('scenario').value)
        self.scenario = scenario
        self.deployment = Deployment.from_scenario(scenario)
        self.auv_count = self.deployment.count
        self.auv_ids = np.arange(self.auv_count, dtype=np.uint32)
        self.auv_ids.flags.writeable = False
        """FleetState.auv_id of every step (the fleet in id order)."""
        wait_for_inputs = self.get_parameter('wait_for_inputs').value
        if self.deployment.needs_goal_pdf and not wait_for_inputs:
            raise ScenarioError('fleet.initial_positions: sampled needs the goal PDF, but '
                                'wait_for_inputs is false')
        self.hosted_ids = hosted_planner_ids(list(hosted or []), self.auv_count)
        self.end_time_s = scenario.time.end_s
        self.step_s = scenario.time.step_s
        self.time_s = scenario.time.start_s
        self.step_index = 0
        self.step_deadline_s = self.get_parameter('step_deadline_s').value
        self.replan_steps = set(replan_times(
            scenario.time, OptimizerSettings.from_scenario(scenario).replan_period_s))
        self.startup_timeout_s = self.get_parameter('startup_timeout_s').value
        self.progress_period_s = self.get_parameter('progress_period_s').value
        self.summary_path = self.get_parameter('summary_path').value
        progress_path = self.get_parameter('progress_path').value
        self.progress = ProgressWriter(Path(progress_path)) if progress_path else None
        self.min_subscribers = self.get_parameter('min_fleet_subscribers').value
        self.min_command_subscribers = self.get_parameter('min_command_subscribers').value
        try:
            self.pacer = StepPacer(step_s=self.step_s, max_real_time_factor=float(
                self.get_parameter('max_real_time_factor').value))
        except ValueError as error:
            raise ScenarioError(str(error)) from error
        self.publish_due_s: float | None = None    # wall time the integrated step goes out
        self.finished = False           # stepped to the end
        self.concluded = False          # and the last answers, the summary and 'finished' out
        self.final_deadline_s = math.inf
        self.run_wall_end_s = math.nan
        self.started = False
        self.collision_count = 0
        self.out_of_step_commands = 0

        self.setup: MissionSetup | None = None
        self.barrier: LockstepBarrier | None = None
        if not self.deployment.needs_goal_pdf:
            self.place(MissionSetup.from_scenario(scenario))
        self.statistics = MissionStatistics(auv_count=self.auv_count)
        self.known_obstacles: list[ObstacleDetection] = []

        self.feed = FeedSender(feed_name, topics.STEP_FEED_TOPICS) if feed_name else None
        """The recorder's step feed: the messages of a step, or of several (FEED_BATCH_BYTES),
        go there in one send."""
        self.readers = {topics.FLEET_STATE: 0, topics.HEADING_COMMANDS: 0}
        """Readers matched with the fleet state's and the batch's publishers (their matched
        events): with a step feed, those topics are published only while not 0."""
        self.clock_publisher = self.create_publisher(Clock, topics.CLOCK, topics.CLOCK_PUBLISHER)
        self.fleet_publisher = self.create_publisher(
            FleetState, topics.FLEET_STATE, topics.STEPPED_PUBLISHER,
            event_callbacks=self.reader_count_of(topics.FLEET_STATE))
        self.obstacle_publisher = self.create_publisher(ObstacleMap, topics.OBSTACLES,
                                                        topics.LATCHED)
        self.collision_publisher = self.create_publisher(CollisionEvent, topics.COLLISIONS,
                                                         topics.STEPPED_PUBLISHER)
        self.heading_subscriptions = [
            self.create_subscription(
                HeadingCommand, f'{topics.auv_namespace(auv_id)}/{topics.HEADING_COMMAND}',
                self.on_heading, topics.STEPPED, raw=True)
            for auv_id in range(self.auv_count) if auv_id not in self.hosted_ids]
        self.hosted_planners: list[int] = []
        self.batch: list[tuple[int, tuple]] = []   # (auv_id, command_values) since the last batch
        self.batch_publisher = None
        self.fleet_readers: list[Callable[[FleetPayload], None]] = []
        self.handed_step: FleetPayload | None = None    # the open step, for its planners
        self.handing_over = False
        self.resume_timer = self.create_timer(HAND_OVER_RESUME_S, self.resume_hand_over,
                                              clock=SteadyClock(clock_type=ClockType.STEADY_TIME))
        self.resume_timer.cancel()
        self.inputs_seen: set[str] = set()
        if wait_for_inputs or self.replan_steps:
            self.create_subscription(GaussianMixture, topics.GOAL_PDF, self.on_goal_pdf,
                                     topics.SNAPSHOT_INPUT)
        if wait_for_inputs:
            self.create_subscription(CurrentModelInfo, topics.CURRENT_MODEL,
                                     lambda _: self.inputs_seen.add(topics.CURRENT_MODEL),
                                     topics.LATCHED)
            self.inputs_needed = {topics.GOAL_PDF, topics.CURRENT_MODEL}
        else:
            self.inputs_needed = set()
        self.wall_start_s = time.monotonic()
        self.last_progress_s = self.wall_start_s
        self.run_wall_start_s = math.nan
        self.obstacle_publisher.publish(ObstacleMap(stamp=stamp_of(self.time_s)))
        self.clock_out_wall_s = -math.inf
        self.clock_out_s = math.nan
        """Wall and simulated time of the last /clock published over DDS."""
        self.send_clock(stamp_fields_of(self.time_s), always=True)
        self.watchdog = self.create_timer(0.01, self.on_watchdog)
        self.get_logger().info(
            f'scenario {scenario.name}: {self.auv_count} AUVs ({self.deployment.rule} '
            f'deployment), {len(self.deployment.polygons)} obstacles, until '
            f't = {self.end_time_s:g} s; waiting for the planners')

    def host(self, planners: Sequence[PlannerNode]) -> None:
        """Step these planners of this process (the AUVs of planner_ids) by direct hand-off:
        each fleet state's values go to their inputs' take_fleet_state (besides /fleet_state)
        and the commands they give to take_hosted_commands, and on to the recorder in one
        HeadingCommandBatch a step."""
        ids = sorted(planner.auv_id for planner in planners)
        if ids != sorted(self.hosted_ids):
            raise ScenarioError(f'planner_ids: {sorted(self.hosted_ids)}, but the planners '
                                f'given are of AUVs {ids}')
        for inputs in {id(planner.inputs): planner.inputs for planner in planners}.values():
            inputs.outbox.readers.append(self.take_hosted_commands)
            self.fleet_readers.append(inputs.take_fleet_state)
        self.hosted_planners = ids
        self.batch_publisher = self.create_publisher(
            HeadingCommandBatch, topics.HEADING_COMMANDS, topics.STEPPED_PUBLISHER,
            event_callbacks=self.reader_count_of(topics.HEADING_COMMANDS))

    def reader_count_of(self, topic: str) -> PublisherEventCallbacks:
        """Callbacks that keep the count of readers matched with topic's publisher."""

        def matched(info: QoSPublisherMatchedInfo) -> None:
            self.readers[topic] = info.current_count

        return PublisherEventCallbacks(matched=matched)

    def send(self, publisher: Publisher, topic: str, payload: bytes) -> None:
        """Publish a stepped message (/fleet_state, the batch), or with a step feed hand it to
        the feed (sent by feed_out) and publish it only while a reader subscribes."""
        if self.feed is None:
            publisher.publish(payload)
            return
        if self.readers[topic]:
            publisher.publish(payload)
        self.feed.add(topic, payload)

    def send_clock(self, stamp: Stamped, *, always: bool = False) -> None:
        """/clock at stamp: without a step feed published every step; with one, handed to the
        feed and published over DDS only if clock_wall_period_s has passed since the last
        (always: the placement's and the last step's). The mixture optimizer and every node on
        simulated time read it there: at rosbag2's or Gazebo's rate, not at every step of a
        simulator that steps a thousand times faster than real time (catch_up_clock sends the
        time of a step the lockstep waits at)."""
        payload = encode_clock(stamp)
        now_s = time.monotonic()
        if (always or self.feed is None
                or now_s - self.clock_out_wall_s >= self.clock_wall_period_s):
            self.publish_clock(payload, now_s)
        if self.feed is not None:
            self.feed.add(topics.CLOCK, payload)

    def catch_up_clock(self, now_s: float) -> None:
        """While the lockstep waits at a step, publish its time over DDS: once clock_wall_period_s
        has passed if its /clock was held back (send_clock), and again every CLOCK_REPEAT_S
        (at least clock_wall_period_s) after the last. A step the planners are slow to answer,
        or that waits for its goal PDF, is never hidden from the nodes on simulated time, not
        even from one that missed its /clock."""
        if self.clock_out_s != self.time_s:
            due_s = self.clock_wall_period_s
        else:
            due_s = max(CLOCK_REPEAT_S, self.clock_wall_period_s)
        if now_s - self.clock_out_wall_s >= due_s:
            self.publish_clock(encode_clock(stamp_fields_of(self.time_s)), now_s)

    def publish_clock(self, payload: bytes, now_s: float) -> None:
        """Publish the current time's /clock over DDS, noting when (clock_out_wall_s)."""
        self.clock_publisher.publish(payload)
        self.clock_out_wall_s = now_s
        self.clock_out_s = self.time_s

    def feed_out(self, *, gather: bool = False) -> None:
        """Send the step feed's messages gathered in one go (logging once if it broke); with
        gather, only once they reach FEED_BATCH_BYTES."""
        if self.feed is not None and (not gather or self.feed.pending_bytes >= FEED_BATCH_BYTES):
            failure = self.feed.flush()
            if failure:
                self.get_logger().error(f'the recorder\'s step feed broke ({failure}): the '
                                        'rest of the run is not recorded')

    def take_hosted_commands(self, commands: Sequence[HostedCommand]) -> None:
        """Commands of planners of this process (a step's, or one given later): into the
        step's batch for the recorder (as published, taken or not), then to the barrier; the
        step is integrated once they complete it."""
        self.batch.extend((command[0], command[4]) for command in commands)
        if self.finished:
            self.conclude_when_answered()
            return
        if not self.started:
            return
        record = self.barrier.record
        accepted = False
        for auv_id, step, course_rad, speed_mps, _ in commands:
            answer = record(auv_id=auv_id, step=step, course_rad=course_rad,
                            speed_mps=speed_mps)
            if answer is not ACCEPTED:
                self.report(answer)
            accepted = accepted or answer.accepted
        if accepted:
            self.advance_when_complete()

    def publish_batch(self, stamp: Stamped) -> None:
        """Publish the commands this process's planners gave since the last batch, as one
        HeadingCommandBatch stamped with the step they answered (none: nothing)."""
        if not self.batch:
            return
        ids, commands = zip(*self.batch)
        self.batch = []
        self.send(self.batch_publisher, topics.HEADING_COMMANDS, encode_command_batch(
            stamp=stamp, step=self.step_index, auv_ids=ids, commands=commands))

    def place(self, setup: MissionSetup) -> None:
        """Take the fleet as deployed (its lockstep starts from the initial headings)."""
        self.setup = setup
        self.barrier = LockstepBarrier(auv_count=setup.auv_count,
                                       initial_course_rad=setup.dynamics.headings_rad,
                                       speed_mps=setup.speed_mps)

    def on_goal_pdf(self, msg: GaussianMixture) -> None:
        """Note the goal PDF as published; a sampled deployment draws the fleet from the
        first valid snapshot (f*(x, t_0)) before the mission starts; once started, the
        snapshot of a replan step ends its long wait (REPLAN_TIMEOUT_S).

        Raises:
            ScenarioError: if the fleet cannot be placed from it (the node exits).
        """
        self.inputs_seen.add(topics.GOAL_PDF)
        if self.started:
            self.end_replan_wait(msg.time_s)
            return
        if self.setup is not None:
            return
        try:
            mixture = decode_mixture(msg)
        except ValueError as error:
            self.get_logger().warning(f'dropped a goal PDF snapshot: {error}')
            return
        try:
            self.place(MissionSetup.from_scenario(self.scenario, goal_pdf=mixture))
        except ValueError as error:
            raise ScenarioError(f'fleet.initial_positions: sampled: {error}') from None
        positions = ', '.join(f'({x / 1000.0:.1f}, {y / 1000.0:.1f})'
                              for x, y in self.setup.dynamics.positions_m)
        self.get_logger().info(f'fleet sampled from the goal PDF at t = {msg.time_s:g} s: '
                               f'{positions} km')

    def end_replan_wait(self, snapshot_time_s: float) -> None:
        """At an open replan step, the snapshot of its time is out: from now on its planners
        get step_deadline_s, as at any step."""
        if (self.step_index in self.replan_steps and self.publish_due_s is None
                and abs(snapshot_time_s - self.time_s) <= STAMP_TOLERANCE * self.step_s):
            self.barrier.set_deadline(self.step_index,
                                      time.monotonic() + self.step_deadline_s)

    def planners_present(self) -> int:
        """Number of AUVs whose heading publisher is matched with our subscription.

        Matched endpoints, not the ROS graph: graph discovery can run ahead of the DDS
        matching, and a message sent before the match is lost.
        """
        return len(self.hosted_planners) + sum(
            1 for subscription in self.heading_subscriptions
            if subscription.get_publisher_count() > 0)

    def unread_command_topics(self) -> list[str]:
        """The heading-command topics of the planners outside this process that lack
        min_command_subscribers subscribers besides ours: the recorder finds a planner's topic
        in the ROS graph, which can show it seconds after our subscription matched it (a
        mission of a few AUVs may be over by then)."""
        if self.min_command_subscribers <= 0:
            return []
        return [subscription.topic_name for subscription in self.heading_subscriptions
                if self.count_subscribers(subscription.topic_name)
                <= self.min_command_subscribers]

    def on_watchdog(self) -> None:
        """Start once planners are up; mark planners stale past the deadline; log progress."""
        now_s = time.monotonic()
        if self.finished:
            self.conclude_when_answered()
            return
        if not self.started:
            if self.setup is None:
                return      # a sampled deployment waits for the goal PDF, however long
            present = self.planners_present()
            missing = sorted(self.inputs_needed - self.inputs_seen)
            ready = (present == self.auv_count and not missing
                     and self.fleet_publisher.get_subscription_count() >= self.min_subscribers
                     and (self.feed is None or self.feed.connect())
                     and not self.unread_command_topics())
            timed_out = now_s - self.wall_start_s > self.startup_timeout_s
            if timed_out and missing:
                # The goal PDF and the current model are waited for however long their nodes
                # take (a current model trained on a loaded machine: minutes): a mission begun
                # without them plans its first steps on other inputs than the next run's.
                self.get_logger().info(f'waiting for {missing} (their nodes are still at work)',
                                       throttle_duration_sec=10.0)
                return
            if ready or timed_out:
                self.get_logger().info(f'starting with {present}/{self.auv_count} planners')
                if self.feed is not None and not self.feed.connect():
                    self.get_logger().error('no recorder listens on the step feed: the run is '
                                            'not recorded')
                unread = self.unread_command_topics()
                if unread:
                    self.get_logger().warning(f'{", ".join(unread)}: no reader but this '
                                              'simulator, the recorder may miss them')
                if self.progress is not None:
                    self.progress.write('started', planners=present, auvs=self.auv_count)
                self.started = True
                self.run_wall_start_s = now_s
                self.publish_step(deadline_s=self.startup_timeout_s)
            return
        if self.publish_due_s is not None:
            if now_s >= self.publish_due_s:
                self.publish_step()
        else:
            for auv_id in self.barrier.expire(now_s, self.setup.active):
                self.get_logger().warning(
                    f'planner of AUV {auv_id} missed step {self.step_index}: marked stale, '
                    'its AUV keeps its last command')
            if self.barrier.complete(self.setup.active):
                self.advance()
            else:
                self.catch_up_clock(now_s)
        if now_s - self.last_progress_s >= self.progress_period_s:
            self.last_progress_s = now_s
            self.log_progress(now_s)

    def log_progress(self, now_s: float) -> None:
        """One progress line: simulated time, wall time, real-time factor, collisions."""
        wall_s = now_s - self.run_wall_start_s
        record = {'time_s': self.time_s, 'end_s': self.end_time_s, 'wall_s': wall_s,
                  'real_time_factor': ((self.time_s - self.setup.start_s) / wall_s
                                       if wall_s > 0 else 0.0),
                  'collisions': self.collision_count, 'stale': int(self.barrier.stale.sum())}
        self.get_logger().info(f'progress {progress_line(record)}')
        if self.progress is not None:
            self.progress.write('progress', **record)

    def on_heading(self, data: bytes) -> None:
        """Take one planner's answer from its topic (its CDR payload, unpacked without a
        message object)."""
        try:
            command = decode_heading_command(data)
        except ValueError as error:
            self.get_logger().warning(f'dropped a HeadingCommand: {error}')
            return
        self.take_command(*command)

    def take_command(self, auv_id: int, step: int, course_rad: float, speed_mps: float) -> None:
        """Take one planner's command from its topic; integrate as soon as every live planner
        has answered."""
        if self.record_command(auv_id, step, course_rad, speed_mps):
            self.advance_when_complete()

    def advance_when_complete(self) -> None:
        """Integrate the open step if every live planner has answered it."""
        if self.publish_due_s is None and self.barrier.complete(self.setup.active):
            self.advance()

    def record_command(self, auv_id: int, step: int, course_rad: float,
                       speed_mps: float) -> bool:
        """Give one planner's command to the barrier (logging why it is not taken); whether
        it was accepted for the open step."""
        if not self.started or self.finished:
            return False
        answer = self.barrier.record(auv_id=auv_id, step=step, course_rad=course_rad,
                                     speed_mps=speed_mps)
        if answer is not ACCEPTED:
            self.report(answer)
        return answer.accepted

    def report(self, answer: Answer) -> None:
        """Log why the barrier refused a command, or what it noted taking it."""
        if answer.reason and (answer.accepted or answer.rejoined):
            self.get_logger().info(answer.reason)
        elif answer.out_of_step:
            # a restarted planner answers the queued steps it was sent: one line a second
            self.out_of_step_commands += 1
            self.get_logger().warning(
                f'{answer.reason} ({self.out_of_step_commands} out-of-step commands dropped '
                'so far)', throttle_duration_sec=1.0)
        elif answer.reason:
            self.get_logger().warning(answer.reason)

    def advance(self) -> None:
        """Integrate one step with the commands gathered, sense, detect collisions, go on."""
        self.publish_batch(stamp_fields_of(self.time_s))
        self.barrier.integrated(self.setup.active)
        step_result = self.setup.integrate(
            course_cmd_rad=self.barrier.course_rad, speed_cmd_mps=self.barrier.speed_mps,
            time_s=self.time_s, dt_s=self.step_s)
        self.time_s += self.step_s
        self.step_index += 1
        self.statistics.update(self.setup)
        for obstacle_index, auv_index in step_result.detections:
            polygon = self.setup.obstacle_polygons[obstacle_index]
            self.known_obstacles.append(ObstacleDetection(
                stamp=stamp_of(self.time_s), obstacle_id=obstacle_index,
                detected_by_auv_id=auv_index, vertices_x=polygon[:, 0].tolist(),
                vertices_y=polygon[:, 1].tolist()))
            self.get_logger().info(
                f'obstacle {obstacle_index} sensed by AUV {auv_index} at t={self.time_s:.0f} s')
        if step_result.detections:
            self.known_obstacles.sort(key=lambda detection: detection.obstacle_id)
            self.obstacle_publisher.publish(ObstacleMap(stamp=stamp_of(self.time_s),
                                                        obstacles=self.known_obstacles))
        for event in step_result.collisions:
            self.collision_count += 1
            self.statistics.record_collision(event, self.time_s)
            self.collision_publisher.publish(CollisionEvent(
                stamp=stamp_of(self.time_s), step=self.step_index,
                kind=COLLISION_KINDS[event.kind], auv_id=int(event.auv), other_id=int(event.other),
                x=float(self.setup.dynamics.positions_m[event.auv, 0]),
                y=float(self.setup.dynamics.positions_m[event.auv, 1]),
                distance=float(event.distance_m)))
            self.get_logger().warning(f'collision at t={self.time_s:.0f} s: {event}')
        if self.time_s >= self.end_time_s - 1e-9:
            self.finish()
            return
        now_s = time.monotonic()
        due_s = self.pacer.next_due(now_s)
        if due_s > now_s:
            # opened now, so that nothing counts for the step integrated; out when it is due
            self.barrier.begin_step(self.step_index, deadline_s=math.inf)
            self.publish_due_s = due_s
        else:
            self.publish_step()

    def publish_step(self, deadline_s: float | None = None) -> None:
        """Publish /clock and the fleet's state at the current step, and open its barrier.

        Args:
            deadline_s: wall seconds the planners get for this step (default: step_deadline_s;
                REPLAN_TIMEOUT_S at a replan step, until its snapshot is out: the planners wait
                for the goal PDF the optimizer solves from this very state).
        """
        self.publish_due_s = None
        stamp = stamp_fields_of(self.time_s)
        self.send_clock(stamp)
        state = self.fleet_state(stamp)
        self.send(self.fleet_publisher, topics.FLEET_STATE, encode_fleet_payload(state))
        self.feed_out(gather=bool(self.fleet_readers))     # hand_over sends the rest
        if deadline_s is not None:
            allowed_s = deadline_s
        elif self.step_index in self.replan_steps:
            allowed_s = REPLAN_TIMEOUT_S
        else:
            allowed_s = self.step_deadline_s
        self.barrier.begin_step(self.step_index, deadline_s=time.monotonic() + allowed_s)
        if self.fleet_readers:
            self.handed_step = state
            if not self.handing_over:
                self.hand_over()

    def resume_hand_over(self) -> None:
        """Go on handing steps over after the executor had its turn."""
        self.resume_timer.cancel()
        if not self.handing_over:
            self.hand_over()

    def hand_over(self) -> None:
        """Give the open step to the planners of this process. Their answers
        (take_hosted_commands) may complete it, integrate and open the next, which this loop
        then gives them in turn: the steps follow one another here rather than nest. After
        HAND_OVER_BURST_S the loop yields to the executor (signals, the other topics, the
        watchdog) and resumes on a timer. The step-feed frames gathered go out as it stops."""
        self.handing_over = True
        try:
            burst_end_s = time.monotonic() + HAND_OVER_BURST_S
            while self.handed_step is not None:
                if time.monotonic() > burst_end_s:
                    self.resume_timer.reset()
                    return
                state, self.handed_step = self.handed_step, None
                for reader in self.fleet_readers:
                    reader(state)
        finally:
            self.handing_over = False
            self.feed_out()

    def fleet_state(self, stamp: Stamped) -> FleetPayload:
        """The FleetState values of the current step (as this process's planners take them,
        and encoded for /fleet_state and the feed)."""
        return fleet_payload(
            stamp=stamp, step=self.step_index, obstacles_known=len(self.known_obstacles),
            auv_ids=self.auv_ids, fields=self.setup.dynamics.state_fields(),
            active=self.setup.active, stale=self.barrier.stale)

    def finish(self) -> None:
        """Publish the final state and stop stepping; conclude once the planners of this
        process have answered it (conclude_when_answered)."""
        stamp = stamp_fields_of(self.time_s)
        self.send_clock(stamp, always=True)
        state = self.fleet_state(stamp)
        self.send(self.fleet_publisher, topics.FLEET_STATE, encode_fleet_payload(state))
        self.feed_out()
        self.finished = True
        self.run_wall_end_s = time.monotonic()
        self.final_deadline_s = self.run_wall_end_s + self.step_deadline_s
        self.handed_step = None
        for reader in self.fleet_readers:   # they answer it, as planners of other processes do
            reader(state)
        self.conclude_when_answered()

    def conclude_when_answered(self) -> None:
        """Once every planner of this process has answered the final state (it may wait for
        the snapshot of that time), or step_deadline_s after it: publish their last batch, then
        write the summary and report 'finished', on which the runner stops the recorder."""
        if self.concluded or (len(self.batch) < len(self.hosted_planners)
                              and time.monotonic() < self.final_deadline_s):
            return
        self.publish_batch(stamp_fields_of(self.time_s))
        self.feed_out()
        if self.feed is not None:
            self.feed.close()       # the recorder reads to its end
        self.concluded = True
        self.log_progress(time.monotonic())
        summary = self.write_summary(completed=True)
        if self.progress is not None:
            self.progress.write('finished')
        self.get_logger().info(
            f'mission finished at t={self.time_s:.0f} s in {summary["wall_s"]:.1f} s wall '
            f'(real-time factor {summary["real_time_factor"]:.0f}), '
            f'{self.collision_count} collisions')

    def write_summary(self, *, completed: bool) -> dict[str, object]:
        """Write summary.json (if asked for) for the run so far; return the summary.

        Before the fleet is placed (stopped while a sampled deployment waited) there is none.
        """
        if self.setup is None or self.barrier is None:
            return {'completed': False}
        end_s = self.run_wall_end_s if self.finished else time.monotonic()
        wall_s = end_s - self.run_wall_start_s if self.started else 0.0
        summary = self.statistics.summary(setup=self.setup, simulated_s=self.time_s,
                                          wall_s=wall_s, stale=self.barrier.stale,
                                          unanswered_steps=self.barrier.unanswered_steps)
        summary['completed'] = completed
        if self.summary_path:
            write_json_atomically(Path(self.summary_path), summary)
        return summary


def hosted_planner_ids(ids: list[int], auv_count: int) -> set[int]:
    """The validated planner_ids parameter: distinct AUVs of the fleet."""
    if len(set(ids)) != len(ids):
        raise ScenarioError(f'planner_ids: ids listed twice in {ids}')
    unknown = [auv_id for auv_id in ids if not 0 <= auv_id < auv_count]
    if unknown:
        raise ScenarioError(f'planner_ids: {unknown} are not AUVs of fleet.count = {auv_count}')
    return set(ids)


def create_simulator(context: Context | None = None,
                     parameter_overrides: list[Parameter] | None = None) -> list[Node]:
    """The simulator node, then the planner_group of its planner_ids (if any) hosted by it."""
    simulator = SimulatorNode(context=context, parameter_overrides=parameter_overrides)
    if not simulator.hosted_ids:
        return [simulator]
    group = create_group(context, [
        *(parameter_overrides or []),
        Parameter('scenario', value=simulator.get_parameter('scenario').value),
        Parameter('auv_ids', value=sorted(simulator.hosted_ids))], fleet_topic=False)
    simulator.host(group[1:])
    return [simulator, *group]


def main(args: list[str] | None = None) -> None:
    """Run the simulator (and the planners of planner_ids) until the mission ends; on Ctrl-C
    write the summary so far."""
    nodes: list[Node] = []

    def make_nodes() -> list[Node]:
        compile_kernels()
        compile_planner_kernels()
        nodes.extend(create_simulator())
        return nodes

    def interrupted() -> None:
        if nodes and not nodes[0].concluded:
            nodes[0].write_summary(completed=nodes[0].finished)

    run_nodes('simulator', make_nodes, args=args,
              until=lambda: bool(nodes) and nodes[0].concluded, on_interrupt=interrupted)


if __name__ == '__main__':
    main()
