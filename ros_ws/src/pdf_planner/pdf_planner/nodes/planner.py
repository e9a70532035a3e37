"""planner node, one per AUV: answers every FleetState step with the eq.-22 HeadingCommand."""
from __future__ import annotations

import math
import time
from collections import deque
from typing import Any, Callable, Sequence

import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, QoSPublisherMatchedInfo
from rclpy.node import Node

from pdf_planner.core.evaluation.baselines import BaselineSettings, baseline_of
from pdf_planner.core.ocean.windows import CurrentWindowClient, WindowRequest
from pdf_planner.core.planning.fleet_view import REFUSALS, FleetView, split_fleet_for
from pdf_planner.core.geometry.polygons import validate_convex_polygon
from pdf_planner.core.planning.goals import GoalAssignment
from pdf_planner.core.planning.inputs import ObstacleMemory, SnapshotHistory
from pdf_planner.core.simulation.lockstep import StepTiming
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.planning.planner import AuvPlanner, compile_kernels
from pdf_planner.core.planning.potential import PeerIndex, PlannerParams
from pdf_planner.core.scenario import Scenario, ScenarioError, default_scenario_path, load_scenario
from pdf_planner.msgs.fleet import FleetPayload, check_lengths, decode_fleet_state
from pdf_planner.msgs.heading import ZERO_GRADIENT, command_values, encode_command
from pdf_planner.msgs.mixture import decode_mixture
from pdf_planner.msgs.time import seconds_of
from pdf_planner.nodes import topics
from pdf_planner.nodes.executors import run_nodes
from pdf_planner_msgs.msg import FleetState, GaussianMixture as GaussianMixtureMsg
from pdf_planner_msgs.msg import HeadingCommand, ObstacleMap
from pdf_planner_msgs.srv import CurrentVelocity

SNAPSHOT_HISTORY = topics.SNAPSHOT_INPUT.depth
"""PDF snapshots kept: those the optimizer has out (the current period's and
topics.SNAPSHOTS_AHEAD more), twice, so that a queued step still finds the one valid at its
time, even after a burst of snapshots for other times (a /clock from elsewhere)."""

RETRY_PERIOD_S = 0.5
"""Wall seconds between retries of a current query the service could not take."""

GRAPH_LOOK_PERIOD_S = RETRY_PERIOD_S
"""Wall seconds for which one look at the graph (is the current service up, who publishes the
goal PDF and the obstacles) stands for every planner of the process: a look costs time that
grows with the graph (tens of milliseconds with 1000 planner nodes in the process), and every
planner asks the same at a window's start or in a wait."""

REQUEST_TIMEOUT_S = 2.0
"""Wall seconds after which an unanswered current query is sent again (a lost response)."""

CURRENT_TIMEOUT_S = 5.0
"""Wall seconds a step waits for its current window before the fallback is used."""

INPUT_WAIT_WARNING_S = 2.0
"""Wall seconds a step may wait for the goal PDF or the obstacle map before the wait is logged
(every INPUT_WAIT_LOG_PERIOD_S): a step normally waits milliseconds, for the snapshot
published at its own time."""

INPUT_WAIT_LOG_PERIOD_S = 5.0
"""Wall seconds between a planner's lines about the same wait."""


def no_current(point: np.ndarray, time_s: float) -> tuple[float, float]:
    """The current of a planner that does not use it: zero."""
    return (0.0, 0.0)


class GraphLook:
    """A graph query's answer, asked again only once period_s of clock() has passed since the
    last time (GRAPH_LOOK_PERIOD_S)."""

    def __init__(self, query: Callable[[], Any], *, period_s: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.query = query
        self.period_s = period_s
        self.clock = clock
        self.answer: Any = None
        self.until_s = -math.inf

    def __call__(self) -> Any:
        """The last answer, or a new one if it is older than period_s."""
        now_s = self.clock()
        if now_s >= self.until_s:
            self.answer = self.query()
            self.until_s = now_s + self.period_s
        return self.answer


SharedInputs = tuple[GaussianMixture | None, list[np.ndarray] | None]
"""(goal-PDF snapshot, obstacles) of a step, as PlannerInputs.shared_inputs looks them up."""

HostedCommand = tuple[int, int, float, float, tuple]
"""(auv_id, step, heading_rad, speed_mps, the HeadingCommand's command_values) of a command
handed to a reader in the planners' process (a simulator hosting them)."""


class CommandOutbox:
    """Hands the heading commands of the planners of one process to the readers there (a
    simulator hosting them): those given while a fleet state is handed to the planners in one
    list once all have answered it (one call for the step, not one per planner), a command
    given later (a step that waited for its inputs) at once."""

    def __init__(self) -> None:
        self.readers: list[Callable[[list[HostedCommand]], None]] = []
        self.held: list[HostedCommand] | None = None

    def hold(self) -> None:
        """Keep the commands given from now on until release()."""
        self.held = []

    def give(self, command: HostedCommand) -> None:
        """A planner's command: kept while held, else handed on now."""
        if self.held is not None:
            self.held.append(command)
        elif self.readers:
            for reader in self.readers:
                reader([command])

    def release(self) -> None:
        """Hand on the commands kept since hold(), if any, and stop keeping them."""
        held, self.held = self.held, None
        if held:
            for reader in self.readers:
                reader(held)


class PlannerInputs:
    """What the planners of one process take from /fleet_state, /goal_pdf and /obstacles: each
    message decoded and checked once for all of them, and the goals they all assign (the
    same for all: one computation per snapshot, not one per planner); and their client of the
    current service, with its retry timer.

    A planner process holds one for its own planner; a planner_group one for all its planners,
    whose own nodes then subscribe to none of these topics.
    """

    def __init__(self, node: Node, scenario: Scenario, *,
                 planners: Callable[[], Sequence[PlannerNode]],
                 reject: Callable[[str], None], fleet_topic: bool = True) -> None:
        """Subscribe node to the three topics (not to /fleet_state unless fleet_topic: the
        simulator of this process hands each step to on_fleet itself); each message goes to
        every planner of planners() (in that order), a refused one to reject(what) instead."""
        self.timing = StepTiming.from_scenario(scenario)
        self.fleet_count = scenario.settings.fleet.count
        self.snapshots = SnapshotHistory(scenario.roi, keep=SNAPSHOT_HISTORY)
        self.obstacles = ObstacleMemory()
        params = PlannerParams.from_scenario(scenario)
        self.goals = (GoalAssignment(params.goals, scenario.roi)
                      if params.attraction == 'goals' else None)
        self.planners = planners
        self.reject = reject
        self.logger = node.get_logger()
        self.last_step = -1
        """The latest step taken (-1: none yet), against which a gap is told."""
        self.outbox = CommandOutbox()
        """The planners' commands for the readers of this process."""
        if fleet_topic:
            node.create_subscription(FleetState, topics.FLEET_STATE, self.on_fleet,
                                     topics.STEPPED, raw=True)
        self.pdf_subscription = node.create_subscription(
            GaussianMixtureMsg, topics.GOAL_PDF, self.on_pdf, topics.SNAPSHOT_INPUT)
        self.obstacle_subscription = node.create_subscription(
            ObstacleMap, topics.OBSTACLES, self.on_obstacles, topics.LATCHED_INPUT)
        self.client = node.create_client(CurrentVelocity, topics.CURRENT_VELOCITY,
                                         qos_profile=topics.SERVICE)
        """The current service's client for every planner of the process: a response reaches
        the reader of every client in the process, and a client per planner made the 200
        answers of a window for 200 planners 40,000 deliveries."""
        node.create_timer(RETRY_PERIOD_S, self.retry_requests,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.service_ready = GraphLook(lambda: self.client.service_is_ready(),
                                       period_s=GRAPH_LOOK_PERIOD_S)
        """Whether the current service is up."""
        self.input_publishers = GraphLook(
            lambda: (self.pdf_subscription.get_publisher_count(),
                     self.obstacle_subscription.get_publisher_count()),
            period_s=GRAPH_LOOK_PERIOD_S)
        """The publishers matched with the goal PDF's and the obstacles' subscriptions."""

    def retry_requests(self) -> None:
        """Every RETRY_PERIOD_S, each planner resends its windows that never got an answer and
        goes on with its steps: one timer for the planners of the process (a timer each cost
        the executor 400 events a second with 200 planners)."""
        for planner in self.planners():
            planner.retry_requests()

    def on_fleet(self, data: bytes) -> None:
        """A step (its CDR payload, read without rclpy's message object) for every planner.

        The message is checked as a whole before it changes anything: a step of the mission
        (0 to the last, stamped at its time) whose arrays have one length; each planner checks
        its rows for itself.
        """
        try:
            msg = decode_fleet_state(data)
        except ValueError as error:
            self.reject(f'a FleetState: {error}')
            return
        self.take_fleet_state(msg)

    def take_fleet_state(self, msg: FleetPayload) -> None:
        """A step for every planner, read (on_fleet) or handed over as its values by the
        simulator of this process (no payload to decode), checked as on_fleet says.

        Its goal-PDF snapshot and obstacles are looked up once for all the planners, which
        take the step in turn without another input arriving in between.
        """
        time_s = seconds_of(msg.stamp)
        problem = self.timing.refusal(msg.step, time_s)
        if not problem:
            try:
                check_lengths(msg)
            except ValueError as error:
                problem = f'step {msg.step}: {error}, no answer'
        if problem:
            self.reject(f'a FleetState: {problem}')
            return
        self.take_step(msg.step)
        planners = self.planners()
        views = split_fleet_for(
            msg.auv_id, msg.x, msg.y, msg.active, msg.stale,
            own_ids=[planner.auv_id for planner in planners], fleet_count=self.fleet_count,
            previous_by_id=[planner.fleet_history(msg) for planner in planners])
        shared = self.shared_inputs(msg, time_s)
        self.outbox.hold()
        try:
            for planner, view in zip(planners, views):
                planner.take_fleet(msg, time_s, view, shared)
        finally:
            self.outbox.release()

    def shared_inputs(self, msg: FleetPayload, time_s: float) -> SharedInputs:
        """The goal-PDF snapshot valid at a step and the obstacles sensed by then (each None
        while it is waited for): the same for every planner of the process."""
        return self.snapshots.at(time_s), self.obstacles.at(msg.obstacles_known, time_s)

    def take_step(self, step: int) -> None:
        """Note step as the latest; say which steps never arrived if it skips some: a reader
        that falls more than its history (topics.STEPPED) behind its publisher loses the oldest
        (a replay faster than its planners), and those steps get no answer."""
        if self.last_step >= 0 and step > self.last_step + 1:
            self.logger.warning(
                f'steps {self.last_step + 1}-{step - 1} of {topics.FLEET_STATE} never arrived, '
                f'so they get no answer (this process fell more than {topics.STEPPED.depth} '
                'steps behind their publisher: a replay faster than its planners?)')
        if step > self.last_step or step == 0:
            self.last_step = step

    def on_pdf(self, msg: GaussianMixtureMsg) -> None:
        """Keep a validated snapshot f*(., t) with its validity [time_s, valid_until_s)."""
        try:
            self.snapshots.add(decode_mixture(msg), time_s=msg.time_s,
                               valid_until_s=msg.valid_until_s)
        except ValueError as error:
            self.reject(f'a goal PDF snapshot: {error}')
            return
        for planner in self.planners():
            planner.process()

    def on_obstacles(self, msg: ObstacleMap) -> None:
        """Keep every valid obstacle (with its detection time); a bad one keeps its last good.

        Only valid entries count towards the map size a FleetState's obstacles_known waits for.
        """
        valid = 0
        for detection in msg.obstacles:
            try:
                vertices = validate_convex_polygon(
                    np.column_stack([np.asarray(detection.vertices_x, dtype=float),
                                     np.asarray(detection.vertices_y, dtype=float)]),
                    f'obstacle {detection.obstacle_id}')
            except ValueError as error:
                self.reject(f'an obstacle: {error}')
                continue
            self.obstacles.add(detection.obstacle_id, sensed_s=seconds_of(detection.stamp),
                               vertices=vertices)
            valid += 1
        self.obstacles.map_held(valid)
        for planner in self.planners():
            planner.process()

    def start_over(self) -> None:
        """Forget the obstacles sensed and the goals (a restarted simulator's step 0): the
        same for every planner of the process, so that calls for the same step after the
        first change nothing more."""
        if self.obstacles.version or self.obstacles.entries:
            self.obstacles = ObstacleMemory()
        if self.goals is not None:
            self.goals.forget()


class PlannerNode(Node):
    """AUV auv_id's planner: eqs. 13-22 on the fleet's states, the PDF, obstacles and current."""

    def __init__(self, *, inputs: PlannerInputs | None = None, **kwargs: Any) -> None:
        """A planner node; inputs: those it shares with the other planners of its process
        (None: it subscribes to them itself)."""
        super().__init__('planner', **kwargs)
        scenario_path = self.declare_parameter(
            'scenario', str(default_scenario_path()),
            ParameterDescriptor(description='path of the scenario YAML')).value
        auv_id = self.declare_parameter(
            'auv_id', 0,
            ParameterDescriptor(description='id of the AUV this planner steers')).value
        energy_weight = self.declare_parameter('energy_weight', -1.0, ParameterDescriptor(
            description='w_E of eq. 21 for this AUV alone; negative: the scenario\'s '
                        'planner.energy_weight')).value
        self.scenario = load_scenario(scenario_path)
        fleet_count = self.scenario.settings.fleet.count
        if not 0 <= auv_id < fleet_count:
            raise ScenarioError(f'auv_id: {auv_id} is not an AUV of fleet.count = {fleet_count}')
        self.auv_id = int(auv_id)
        self.fleet_count = fleet_count
        self.weight_overrides = {'energy_weight': energy_weight if energy_weight >= 0.0 else None}
        self.inputs = inputs or PlannerInputs(self, self.scenario, planners=lambda: [self],
                                              reject=self.reject)
        self.planner = AuvPlanner.from_scenario(self.scenario, auv_id=self.auv_id,
                                                goals=self.inputs.goals, **self.weight_overrides)
        self.baseline = BaselineSettings.from_scenario(self.scenario)
        self.steering = baseline_of(self.baseline, self.scenario.roi,
                                    speed_max_mps=self.planner.params.speed_mps)
        self.pending: deque[tuple[FleetPayload, float, FleetView]] = deque()
        self.obstacles_set: list[np.ndarray] | None = None
        """The obstacles list the planner (and a baseline's steering) was last given."""
        self.current = CurrentWindowClient(
            self.planner.current, start_s=self.scenario.time.start_s,
            end_s=self.scenario.time.end_s, speed_mps=self.planner.params.speed_mps,
            roi=self.scenario.roi, send=self.send, current_timeout_s=CURRENT_TIMEOUT_S,
            request_timeout_s=REQUEST_TIMEOUT_S, clock=time.monotonic)
        self.needs_current = (self.steering is None
                              and self.planner.params.energy_weight > 0.0)
        self.current_at: Callable[[np.ndarray, float], tuple[float, float] | None] = (
            self.current.current_at if self.needs_current else no_current)
        """v(point, time_s) from the current windows, None (asked for) to wait; zero for a
        planner that does not use the current (a baseline, or w_E = 0)."""
        self.out_of_mission = False
        self.input_wait: tuple[int, float, float] | None = None
        """(step, wall time it began waiting, wall time its next line is due)."""
        self.previous_positions: np.ndarray | None = None    # last queued step, by id
        self.answered = 0
        self.dropped = 0
        self.last_step = -1
        self.command_subscribers = 0
        """Readers matched with this planner's command topic (its publisher's matched event)."""
        self.publisher = self.create_publisher(
            HeadingCommand, topics.HEADING_COMMAND, topics.STEPPED_PUBLISHER,
            event_callbacks=PublisherEventCallbacks(matched=self.on_command_matched))
        params = self.planner.params
        self.get_logger().info(
            f'AUV {self.auv_id}: mode {self.baseline.mode}, w_f = {params.attraction_weight:g}, '
            f'w_E = {params.energy_weight:g}, eta = {params.repulsion_gain:g}, cut-out '
            f'{params.cutout}')

    def publish_command(self, msg: FleetPayload, heading_rad: float, speed_mps: float,
                        gradient: Sequence[float],
                        attraction_gradient: Sequence[float] = ZERO_GRADIENT,
                        obstacle_gradient: Sequence[float] = ZERO_GRADIENT,
                        repulsion_gradient: Sequence[float] = ZERO_GRADIENT,
                        flow_gradient: Sequence[float] = ZERO_GRADIENT,
                        escaping: bool = False) -> None:
        """Answer step msg: publish the HeadingCommand on this AUV's topic (the gradients as
        (x, y), as HeadingCommand holds them), and give the command to the readers of this
        process (a simulator hosting this planner: CommandOutbox). With such readers a
        planner publishes only while a reader of its topic is matched (a tool that subscribes):
        the simulator takes its commands directly and the recorder in the simulator's batch."""
        values = command_values(
            msg.stamp_sec, msg.stamp_nanosec, self.auv_id, msg.step, heading_rad, speed_mps,
            gradient, attraction_gradient, obstacle_gradient, repulsion_gradient, flow_gradient,
            escaping)
        outbox = self.inputs.outbox
        if not outbox.readers or self.command_subscribers:
            self.publisher.publish(encode_command(values))
        outbox.give((self.auv_id, msg.step, heading_rad, speed_mps, values))
        self.answered += 1

    def on_command_matched(self, info: QoSPublisherMatchedInfo) -> None:
        """Keep the count of readers of the command topic, which a planner with command
        readers publishes to only while it is not 0 (a count it need not ask for each step)."""
        self.command_subscribers = info.current_count

    def reject(self, what: str) -> None:
        """Log a dropped input; the last good state stays in use."""
        self.dropped += 1
        self.get_logger().warning(f'dropped {what}')

    def fleet_history(self, msg: FleetPayload) -> np.ndarray | None:
        """The positions by id of the last step taken, against which msg's view is split (None
        at the first step, and at step 0 again: a restarted simulator)."""
        return None if self.restarted(msg) else self.previous_positions

    def restarted(self, msg: FleetPayload) -> bool:
        """Whether msg is step 0 again after later steps: a restarted simulator."""
        return msg.step == 0 and self.last_step > 0

    def take_fleet(self, msg: FleetPayload, time_s: float, view: FleetView,
                   shared: SharedInputs | None) -> None:
        """Queue a step that PlannerInputs took (view: its rows for this planner, split against
        fleet_history; shared: its snapshot and obstacles); it is answered once its obstacles,
        PDF and current are at hand.

        Refused without changing anything: a row that is not valid, a step not later than the
        last one taken. Step 0 again, after later ones, is a restarted simulator: the planner
        starts over.
        """
        restart = self.restarted(msg)
        if not self.usable(msg, view):
            return
        if msg.step <= self.last_step and not restart:
            self.reject(f'step {msg.step}: repeated or out of order (last step {self.last_step})')
            return
        if restart:
            self.start_over()
            shared = None       # looked up again: the obstacles sensed are forgotten
        self.last_step = msg.step
        self.previous_positions = view.positions_by_id
        if self.pending:
            self.pending.append((msg, time_s, view))
            self.process()
            return
        inputs = self.inputs_of(msg, time_s, view, shared)
        if inputs is None:
            self.pending.append((msg, time_s, view))
        else:
            self.answer(msg, time_s, view, inputs)

    def start_over(self) -> None:
        """Forget the mission so far (a restarted simulator's step 0 arrived): the steps not yet
        answered, the obstacles sensed, the escape and goal state; the PDF snapshots and current
        windows stay (the same scenario's)."""
        self.get_logger().warning(f'step 0 after step {self.last_step}: the simulator started '
                                  'over, and so does this planner')
        self.pending.clear()
        self.inputs.start_over()
        self.planner = AuvPlanner.from_scenario(self.scenario, auv_id=self.auv_id,
                                                goals=self.inputs.goals, **self.weight_overrides)
        self.obstacles_set = None
        self.steering = baseline_of(self.baseline, self.scenario.roi,
                                    speed_max_mps=self.planner.params.speed_mps)
        self.out_of_mission = False
        self.input_wait = None

    def usable(self, msg: FleetPayload, view: FleetView) -> bool:
        """Whether this planner answers the step of view; not (logged) if any row is refused
        (an unknown or repeated id, a position that is not finite: no simulator sends one) or
        our own AUV has no row. Its arrays' lengths were checked (PlannerInputs)."""
        if view.refused:
            reasons = [REFUSALS[int(view.refusals[row])].format(id=int(msg.auv_id[row]))
                       for row in np.flatnonzero(view.refusals).tolist()]
            self.reject(f'step {msg.step}: {", ".join(reasons)}: the whole state refused, no '
                        'answer')
            return False
        if view.own_row < 0:
            self.reject(f'step {msg.step}: no valid state of AUV {self.auv_id}, no answer')
            return False
        return True

    def send(self, plan: WindowRequest) -> bool:
        """Call the service for one window now; False (retried) if it is not up."""
        if not self.inputs.service_ready():
            self.get_logger().warning(
                f'current service {topics.CURRENT_VELOCITY} not ready; retrying',
                throttle_duration_sec=10.0)
            return False
        x, y, t = plan.query_points()
        request = CurrentVelocity.Request(x=x.tolist(), y=y.tolist(), t=t.tolist())
        self.inputs.client.call_async(request).add_done_callback(
            lambda future, plan=plan: self.on_current(plan, future))
        return True

    def retry_requests(self) -> None:
        """Resend the windows that never got an answer; go on with the steps (PlannerInputs'
        timer)."""
        self.current.retry()
        self.process()

    def on_current(self, plan: WindowRequest, future: Any) -> None:
        """Keep an answered window; a refusal or malformed answer is asked for again."""
        response = future.result()
        if response is None or not response.success:
            self.current.refused(plan)
            self.reject(f'a current answer for window {plan.index}: '
                        + (response.message if response is not None else 'no response'))
            return
        try:
            back = self.current.answered(plan, response.u, response.v)
        except ValueError as error:
            self.reject(f'a current answer for window {plan.index}: {error}')
            return
        if back:
            self.get_logger().info(back)
        self.process()

    def process(self) -> None:
        """Answer the queued steps, in order, as far as their inputs allow (a step leaves the
        queue before it is answered: its answer may bring the next step)."""
        while self.pending:
            inputs = self.inputs_of(*self.pending[0])
            if inputs is None:
                return
            self.answer(*self.pending.popleft(), inputs)

    def inputs_of(self, msg: FleetPayload, time_s: float, view: FleetView,
                  shared: SharedInputs | None = None
                  ) -> tuple[()] | tuple[GaussianMixture, list[np.ndarray],
                                         tuple[float, float]] | None:
        """The goal PDF, the obstacles and the current a step is planned on; None while it
        waits for them; () if our AUV is inactive in it (it needs none). shared: the step's
        snapshot and obstacles as PlannerInputs looked them up (None: looked up here, for a
        step that waited)."""
        if not msg.active[view.own_row]:
            return ()
        own = view.positions_by_id[self.auv_id]
        mixture, obstacles = shared or self.inputs.shared_inputs(msg, time_s)
        current = self.current_at(own, time_s)
        if mixture is None or obstacles is None:
            self.report_input_wait(msg, mixture is None, obstacles is None)
            return None
        if current is None:
            current, outage = self.current.fallback(own, time_s)
            if outage:
                self.get_logger().error(outage)
            if current is None:
                return None
        return mixture, obstacles, current

    def report_input_wait(self, msg: FleetPayload, pdf_missing: bool,
                          obstacles_missing: bool) -> None:
        """Log (throttled) a step that has waited over INPUT_WAIT_WARNING_S for the goal PDF
        or the obstacle map, with the publishers matched: none (discovery) or some (delivery)."""
        now_s = time.monotonic()
        if self.input_wait is None or self.input_wait[0] != msg.step:
            self.input_wait = (msg.step, now_s, now_s + INPUT_WAIT_WARNING_S)
            return
        step, began_s, log_due_s = self.input_wait
        if now_s < log_due_s:
            return
        self.input_wait = (step, began_s, now_s + INPUT_WAIT_LOG_PERIOD_S)
        waited_s = now_s - began_s
        missing = []
        inputs = self.inputs
        pdf_publishers, obstacle_publishers = inputs.input_publishers()
        if pdf_missing:
            missing.append(f'{topics.GOAL_PDF} (snapshots held: {len(inputs.snapshots)}, '
                           f'publishers: {pdf_publishers})')
        if obstacles_missing:
            missing.append(f'{topics.OBSTACLES} ({inputs.obstacles.entries} of '
                           f'{msg.obstacles_known} obstacles, publishers: '
                           f'{obstacle_publishers})')
        self.get_logger().warning(f'step {msg.step} has waited {waited_s:.1f} s for '
                                  + ' and '.join(missing))

    def answer_inactive(self, msg: FleetPayload) -> None:
        """Answer a step in which our AUV is inactive (it left W or hit an obstacle; the
        simulator no longer moves it) with speed 0 and nothing planned: no PDF or current is
        needed (a query per step for a point outside W once flooded the current service), and
        the answer still tells the simulator that this planner is alive."""
        if not self.out_of_mission:
            self.out_of_mission = True
            self.get_logger().info(f'step {msg.step}: AUV {self.auv_id} is inactive, out of '
                                   'the mission: answering with speed 0, nothing planned')
        self.publish_command(msg, float(self.planner.last_heading_rad), 0.0, ZERO_GRADIENT)

    def answer(self, msg: FleetPayload, time_s: float, view: FleetView,
               inputs: tuple[()] | tuple[GaussianMixture, list[np.ndarray],
                                         tuple[float, float]]) -> None:
        """Compute and publish the heading of one step on its inputs (inputs_of).

        Every peer repels (eq. 18), but an unsteered one (stale planner) cuts no FOV out of the
        PDF (eq. 14): nobody keeps it on its area, so the others move in to cover it.
        """
        if not inputs:
            self.answer_inactive(msg)
            return
        mixture, obstacles, current = inputs
        field = self.planner.field
        if field.mixture is not mixture:
            field.set_mixture(mixture)
        if obstacles is not self.obstacles_set:     # ObstacleMemory.at: a new list, a change
            self.planner.set_obstacles(obstacles)
            if self.steering is not None:
                self.steering.set_obstacles(obstacles)
            self.obstacles_set = obstacles
        if self.steering is not None:
            self.answer_baseline(msg, view, mixture)
            return
        decision = self.planner.step(
            view.positions_by_id[self.auv_id], time_s, peers=PeerIndex.of_rows(view.peers_m),
            previous_peers=PeerIndex.of_rows(view.previous_peers_m), current_mps=current,
            steered_by_id=view.steered_by_id)
        terms = decision.terms
        self.publish_command(       # the gradients as lists: read at once, not item by item
            msg, float(decision.heading_rad), float(self.planner.params.speed_mps),
            terms.gradient.tolist(), terms.attraction_gradient.tolist(),
            terms.obstacle_gradient.tolist(), terms.repulsion_gradient.tolist(),
            terms.flow_gradient.tolist(), bool(decision.escaping))

    def answer_baseline(self, msg: FleetPayload, view: FleetView,
                        mixture: GaussianMixture) -> None:
        """Publish a baseline's command (core.evaluation.baselines): station or Lloyd."""
        command = self.steering.command(self.auv_id, view.steered_by_id, mixture,
                                        self.planner.field, self.planner.last_heading_rad)
        self.planner.last_heading_rad = command.heading_rad
        self.publish_command(
            msg, float(command.heading_rad), float(command.speed_mps), -command.steering,
            -command.steering - command.obstacle_gradient, command.obstacle_gradient)


def create_planner() -> list[Node]:
    """The kernels loaded (compile_kernels), then the planner node."""
    compile_kernels()
    return [PlannerNode()]


def main(args: list[str] | None = None) -> None:
    """Run one planner until shutdown; exit 1 with the reason for a bad scenario."""
    run_nodes('planner', create_planner, args=args)
