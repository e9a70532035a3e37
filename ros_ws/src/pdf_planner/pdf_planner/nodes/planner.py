"""planner node, one per AUV: answers every FleetState step with the eq.-22 HeadingCommand."""
from __future__ import annotations

import math
import time
from collections import deque
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from pdf_planner.core.baselines import (BaselineSettings, LloydCoverage, approach,
                                        lloyd_steering)
from pdf_planner.core.current_cache import (CurrentWindow, WindowRequest, plan_window,
                                            window_index)
from pdf_planner.core.fleet_view import REFUSALS, FleetView, split_fleet
from pdf_planner.core.lockstep import StepTiming
from pdf_planner.core.geometry import validate_convex_polygon
from pdf_planner.core.mixture import GaussianMixture
from pdf_planner.core.planner import AuvPlanner
from pdf_planner.core.potential import PeerIndex
from pdf_planner.core.scenario import ScenarioError, as_int, default_scenario_path, load_scenario
from pdf_planner.nodes import topics
from pdf_planner.nodes.executors import run_nodes
from pdf_planner.nodes.fleet_messages import FleetPayload, check_lengths, fleet_state_of
from pdf_planner.nodes.heading_messages import heading_command_cdr
from pdf_planner.nodes.mixture_messages import mixture_from_msg
from pdf_planner_msgs.msg import FleetState, GaussianMixture as GaussianMixtureMsg
from pdf_planner_msgs.msg import HeadingCommand, ObstacleMap
from pdf_planner_msgs.srv import CurrentVelocity

SNAPSHOT_HISTORY = 4
"""PDF snapshots kept, so a queued step still finds the one valid at its time."""

RETRY_PERIOD_S = 0.5
"""Wall seconds between retries of a current query the service could not take."""

REQUEST_TIMEOUT_S = 2.0
"""Wall seconds after which an unanswered current query is sent again (a lost response)."""

CURRENT_TIMEOUT_S = 5.0
"""Default wall seconds a step waits for its current window before the fallback is used."""

INPUT_WAIT_WARNING_S = 2.0
"""Wall seconds a step may wait for the goal PDF or the obstacle map before the wait is logged
(every 5 s): a step normally waits milliseconds, for the snapshot published at its own time."""


def seconds_of(stamp: Time) -> float:
    """A builtin_interfaces/Time as seconds."""
    return stamp.sec + 1e-9 * stamp.nanosec


class PlannerNode(Node):
    """AUV auv_id's planner: eqs. 13-22 on the fleet's states, the PDF, obstacles and current."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__('planner', **kwargs)
        scenario_path = self.declare_parameter(
            'scenario', str(default_scenario_path()),
            ParameterDescriptor(description='path to the scenario YAML')).value
        auv_id = self.declare_parameter(
            'auv_id', 0,
            ParameterDescriptor(description='id of the AUV this planner steers')).value
        weights = {
            name: self.declare_parameter(name, -1.0, ParameterDescriptor(
                description=f'{label}; negative: the scenario planner.{name}')).value
            for name, label in (('attraction_weight', 'w_f of eq. 21'),
                                ('energy_weight', 'w_E of eq. 21'))}
        self.current_timeout_s = self.declare_parameter(
            'current_timeout_s', CURRENT_TIMEOUT_S, ParameterDescriptor(
                description='[s] wall time a step waits for the current service before it uses '
                            'the last cached window (or zero current), logged')).value
        self.scenario = load_scenario(scenario_path)
        fleet_count = as_int(self.scenario.section('fleet').get('count'), 'fleet.count',
                             minimum=1)
        if not 0 <= auv_id < fleet_count:
            raise ScenarioError(f'auv_id: {auv_id} is not an AUV of fleet.count = {fleet_count}')
        self.auv_id = int(auv_id)
        self.fleet_count = fleet_count
        self.weight_overrides = {name: (value if value >= 0.0 else None)
                                 for name, value in weights.items()}
        self.planner = AuvPlanner.from_scenario(self.scenario, auv_id=self.auv_id,
                                                **self.weight_overrides)
        self.timing = StepTiming.from_scenario(self.scenario)
        self.baseline = BaselineSettings.from_scenario(self.scenario)
        self.lloyd = (LloydCoverage(self.scenario.roi, cell_m=self.baseline.lloyd_cell_m)
                      if self.baseline.mode == 'lloyd' else None)
        self.home_m: np.ndarray | None = None
        self.needs_current = (self.baseline.mode == 'pdf'
                              and self.planner.params.energy_weight > 0.0)
        self.pending: deque[tuple[FleetPayload, float, FleetView]] = deque()
        self.snapshots: list[tuple[float, float, GaussianMixture]] = []
        self.obstacle_polygons: dict[int, tuple[float, np.ndarray]] = {}
        self.obstacle_entries = 0
        self.obstacle_version = 0
        self.obstacle_key: tuple[int, int] | None = None
        self.windows: dict[int, CurrentWindow] = {}
        self.requested: dict[int, WindowRequest] = {}
        self.in_flight: dict[int, float] = {}
        self.current_wait_since_s: float | None = None
        self.current_outage = False
        self.out_of_mission = False
        self.input_wait: tuple[int, float] | None = None    # (step, wall time it began waiting)
        self.previous_positions: np.ndarray | None = None    # last queued step, by id
        self.answered = 0
        self.dropped = 0
        self.last_step = -1
        self.publisher = self.create_publisher(HeadingCommand, topics.HEADING_COMMAND,
                                               topics.STEPPED_PUBLISHER)
        self.client = self.create_client(CurrentVelocity, topics.CURRENT_VELOCITY,
                                         qos_profile=topics.SERVICE)
        self.create_subscription(FleetState, topics.FLEET_STATE, self.on_fleet, topics.STEPPED,
                                 raw=True)
        self.pdf_subscription = self.create_subscription(
            GaussianMixtureMsg, topics.GOAL_PDF, self.on_pdf, topics.LATCHED_INPUT)
        self.obstacle_subscription = self.create_subscription(
            ObstacleMap, topics.OBSTACLES, self.on_obstacles, topics.LATCHED_INPUT)
        self.create_timer(RETRY_PERIOD_S, self.retry_requests,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        params = self.planner.params
        self.get_logger().info(
            f'AUV {self.auv_id}: mode {self.baseline.mode}, w_f = {params.attraction_weight:g}, '
            f'w_E = {params.energy_weight:g}, eta = {params.repulsion_gain:g}, cut-out '
            f'{params.cutout}')

    def reject(self, what: str) -> None:
        """Log a dropped input; the last good state stays in use."""
        self.dropped += 1
        self.get_logger().warning(f'dropped {what}')

    def on_pdf(self, msg: GaussianMixtureMsg) -> None:
        """Keep a validated snapshot f*(., t) with its validity [time_s, valid_until_s)."""
        try:
            mixture = mixture_from_msg(msg)
            if math.isnan(msg.valid_until_s) or msg.valid_until_s <= msg.time_s:
                raise ValueError(f'GaussianMixture.valid_until_s: {msg.valid_until_s} is not '
                                 f'after time_s {msg.time_s}')
            roi = self.scenario.roi
            if (mixture.roi.length_x_m, mixture.roi.length_y_m) != (roi.length_x_m,
                                                                    roi.length_y_m):
                raise ValueError('GaussianMixture: ROI differs from the scenario')
        except ValueError as error:
            self.reject(f'a goal PDF snapshot: {error}')
            return
        self.snapshots = sorted(
            [entry for entry in self.snapshots if entry[0] != msg.time_s]
            + [(msg.time_s, msg.valid_until_s, mixture)], key=lambda entry: entry[0])
        self.snapshots = self.snapshots[-SNAPSHOT_HISTORY:]
        self.process()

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
            self.obstacle_polygons[detection.obstacle_id] = (
                seconds_of(detection.stamp), vertices)
            self.obstacle_version += 1
            valid += 1
        self.obstacle_entries = max(self.obstacle_entries, valid)
        self.process()

    def on_fleet(self, data: bytes) -> None:
        """Queue a valid step (its CDR payload, read without rclpy's message object); it is
        answered once its obstacles, PDF and current are at hand.

        The message is checked as a whole before it changes anything: a step of the mission
        (0 to the last, stamped at its time), later than the last one taken, every row valid.
        Step 0 again, after later ones, is a restarted simulator: the planner starts over.
        """
        try:
            msg = fleet_state_of(data)
        except ValueError as error:
            self.reject(f'a FleetState: {error}')
            return
        time_s = seconds_of(msg.stamp)
        problem = self.timing.refusal(msg.step, time_s)
        if problem:
            self.reject(f'a FleetState: {problem}')
            return
        restart = msg.step == 0 and self.last_step > 0
        if msg.step <= self.last_step and not restart:
            self.reject(f'step {msg.step}: repeated or out of order (last step {self.last_step})')
            return
        view = self.parse_fleet(msg, None if restart else self.previous_positions)
        if view is None:
            return
        if restart:
            self.start_over()
        self.last_step = msg.step
        self.previous_positions = view.positions_by_id
        self.pending.append((msg, time_s, view))
        self.process()

    def start_over(self) -> None:
        """Forget the mission so far (a restarted simulator's step 0 arrived): the steps not yet
        answered, the obstacles sensed, the escape and goal state; the PDF snapshots and current
        windows stay (the same scenario's)."""
        self.get_logger().warning(f'step 0 after step {self.last_step}: the simulator started '
                                  'over, and so does this planner')
        self.pending.clear()
        self.planner = AuvPlanner.from_scenario(self.scenario, auv_id=self.auv_id,
                                                **self.weight_overrides)
        self.obstacle_polygons.clear()
        self.obstacle_entries = 0
        self.obstacle_key = None
        self.home_m = None
        self.out_of_mission = False
        self.input_wait = None

    def parse_fleet(self, msg: FleetPayload,
                    previous_by_id: np.ndarray | None) -> FleetView | None:
        """The vehicles of a step as this planner uses them; None (logged) if any row is
        refused (an unknown or repeated id, a position that is not finite: no simulator sends
        one) or our own AUV has no row."""
        try:
            check_lengths(msg)
        except ValueError as error:
            self.reject(f'step {msg.step}: {error}, no answer')
            return None
        view = split_fleet(msg.auv_id, msg.x, msg.y, msg.active, msg.stale, own_id=self.auv_id,
                           fleet_count=self.fleet_count, previous_by_id=previous_by_id)
        if view.refused:
            reasons = [REFUSALS[int(view.refusals[row])].format(id=int(msg.auv_id[row]))
                       for row in np.flatnonzero(view.refusals).tolist()]
            self.reject(f'step {msg.step}: {", ".join(reasons)}: the whole state refused, no '
                        'answer')
            return None
        if view.own < 0:
            self.reject(f'step {msg.step}: no valid state of AUV {self.auv_id}, no answer')
            return None
        return view

    def snapshot_at(self, time_s: float) -> GaussianMixture | None:
        """The snapshot valid at time_s (the earliest one before any), None to wait."""
        for start_s, until_s, mixture in reversed(self.snapshots):
            if start_s <= time_s < until_s:
                return mixture
        if self.snapshots and time_s < self.snapshots[0][0]:
            return self.snapshots[0][2]
        return None

    def obstacles_at(self, msg: FleetPayload, time_s: float) -> list[np.ndarray] | None:
        """The obstacles sensed by time_s, None to wait for a fuller ObstacleMap."""
        if self.obstacle_entries < msg.obstacles_known:
            return None
        return [vertices for _, (stamp_s, vertices) in sorted(self.obstacle_polygons.items())
                if stamp_s <= time_s + 1e-9]

    def current_at(self, point: np.ndarray, time_s: float) -> np.ndarray | None:
        """v(point, time_s) from the cached windows, None (request sent) to wait."""
        if not self.needs_current:
            return np.zeros(2)
        settings = self.planner.current
        start_s = self.scenario.time.start_s
        index = window_index(time_s, start_s=start_s, horizon_s=settings.horizon_s)
        window = self.windows.get(index)
        if window is not None and window.covers(point, time_s):
            if time_s >= start_s + (index + 0.5) * settings.horizon_s:
                self.prefetch(index + 1, point, time_s)
            return window.at(point, time_s)
        if index in self.requested and (window is None or index in self.in_flight):
            return None
        self.windows.pop(index, None)
        self.request(plan_window(index, point, time_s, start_s=start_s, settings=settings,
                                 speed_mps=self.planner.params.speed_mps,
                                 roi=self.scenario.roi))
        return None

    def prefetch(self, index: int, point: np.ndarray, time_s: float) -> None:
        """Ask for window index ahead of time, around the AUV's position now."""
        if index in self.requested or time_s >= self.scenario.time.end_s:
            return
        self.request(plan_window(index, point, time_s, start_s=self.scenario.time.start_s,
                                 settings=self.planner.current,
                                 speed_mps=self.planner.params.speed_mps, roi=self.scenario.roi))

    def request(self, plan: WindowRequest) -> None:
        """Send a CurrentVelocity query for one window (retried by a timer if refused)."""
        self.requested[plan.index] = plan
        for old in [index for index in self.requested if index < plan.index - 1]:
            self.requested.pop(old)
            self.windows.pop(old, None)
        self.send(plan)

    def send(self, plan: WindowRequest) -> None:
        """Call the service for plan now, or leave it to retry_requests if it is not up."""
        if not self.client.service_is_ready():
            self.get_logger().warning(
                f'current service {topics.CURRENT_VELOCITY} not ready; retrying',
                throttle_duration_sec=10.0)
            return
        x, y, t = plan.query_points()
        request = CurrentVelocity.Request(x=x.tolist(), y=y.tolist(), t=t.tolist())
        self.in_flight[plan.index] = time.monotonic()
        self.client.call_async(request).add_done_callback(
            lambda future, plan=plan: self.on_current(plan, future))

    def retry_requests(self) -> None:
        """Resend requested windows that never got an answer."""
        for index, plan in list(self.requested.items()):
            sent_s = self.in_flight.get(index)
            if index not in self.windows and (
                    sent_s is None or time.monotonic() - sent_s > REQUEST_TIMEOUT_S):
                self.send(plan)
        self.process()

    def fallback_current(self, point: np.ndarray, time_s: float) -> np.ndarray | None:
        """The last cached window's current (clamped), or zero, once the service is overdue.

        None while the wait is shorter than current_timeout_s; the outage is logged once.
        """
        now_s = time.monotonic()
        if self.current_wait_since_s is None:
            self.current_wait_since_s = now_s
        if not self.current_outage and now_s - self.current_wait_since_s < self.current_timeout_s:
            return None
        latest = max(self.windows, default=None)
        if not self.current_outage:
            self.current_outage = True
            source = 'zero current' if latest is None else f'cached window {latest}'
            self.get_logger().error(
                f'current service silent for {now_s - self.current_wait_since_s:.1f} s: '
                f'planning on the {source} until it answers')
        return np.zeros(2) if latest is None else self.windows[latest].at(point, time_s)

    def on_current(self, plan: WindowRequest, future: Any) -> None:
        """Store an answered window; a refusal or malformed answer is retried."""
        self.in_flight.pop(plan.index, None)
        if self.requested.get(plan.index) is not plan:
            return
        response = future.result()
        try:
            if response is None or not response.success:
                raise ValueError(response.message if response is not None else 'no response')
            self.windows[plan.index] = plan.window(response.u, response.v)
        except ValueError as error:
            self.reject(f'a current answer for window {plan.index}: {error}')
            return
        self.current_wait_since_s = None
        if self.current_outage:
            self.current_outage = False
            self.get_logger().info(f'current service back: window {plan.index} received')
        self.process()

    def process(self) -> None:
        """Answer the queued steps, in order, as far as their inputs allow."""
        while self.pending:
            msg, time_s, view = self.pending[0]
            if not msg.active[view.rows[view.own]]:
                self.pending.popleft()
                self.answer_inactive(msg)
                continue
            own = view.positions_by_id[self.auv_id]
            mixture = self.snapshot_at(time_s)
            obstacles = self.obstacles_at(msg, time_s)
            current = self.current_at(own, time_s)
            if mixture is None or obstacles is None:
                self.report_input_wait(msg, mixture is None, obstacles is None)
                return
            if current is None:
                current = self.fallback_current(own, time_s)
                if current is None:
                    return
            else:
                self.current_wait_since_s = None
            self.pending.popleft()
            self.answer(msg, time_s, view, mixture, obstacles, current)

    def report_input_wait(self, msg: FleetPayload, pdf_missing: bool,
                          obstacles_missing: bool) -> None:
        """Log (throttled) a step that has waited over INPUT_WAIT_WARNING_S for the goal PDF
        or the obstacle map, with the publishers matched: none (discovery) or some (delivery)."""
        now_s = time.monotonic()
        if self.input_wait is None or self.input_wait[0] != msg.step:
            self.input_wait = (msg.step, now_s)
            return
        waited_s = now_s - self.input_wait[1]
        if waited_s < INPUT_WAIT_WARNING_S:
            return
        missing = []
        if pdf_missing:
            missing.append(f'{topics.GOAL_PDF} (snapshots held: {len(self.snapshots)}, '
                           f'publishers: {self.pdf_subscription.get_publisher_count()})')
        if obstacles_missing:
            missing.append(f'{topics.OBSTACLES} ({self.obstacle_entries} of '
                           f'{msg.obstacles_known} obstacles, publishers: '
                           f'{self.obstacle_subscription.get_publisher_count()})')
        self.get_logger().warning(f'step {msg.step} has waited {waited_s:.1f} s for '
                                  + ' and '.join(missing), throttle_duration_sec=5.0)

    def answer_inactive(self, msg: FleetPayload) -> None:
        """Answer a step in which our AUV is inactive (it left W or hit an obstacle; the
        simulator no longer moves it) with speed 0 and nothing planned: no PDF or current is
        needed (a query per step for a point outside W once flooded the current service), and
        the answer still tells the simulator that this planner is alive."""
        if not self.out_of_mission:
            self.out_of_mission = True
            self.get_logger().info(f'step {msg.step}: AUV {self.auv_id} is inactive, out of '
                                   'the mission: answering with speed 0, nothing planned')
        self.publisher.publish(heading_command_cdr(
            stamp=msg.stamp, auv_id=self.auv_id, step=msg.step,
            heading_rad=float(self.planner.last_heading_rad), speed_mps=0.0,
            gradient=(0.0, 0.0)))
        self.answered += 1

    def answer(self, msg: FleetPayload, time_s: float, view: FleetView,
               mixture: GaussianMixture, obstacles: list[np.ndarray],
               current: np.ndarray) -> None:
        """Compute and publish the heading of one step.

        Every peer repels (eq. 18), but an unsteered one (stale planner) cuts no FOV out of the
        PDF (eq. 14): nobody keeps it on its area, so the others move in to cover it.
        """
        field = self.planner.field
        if field.mixture is not mixture:
            field.set_mixture(mixture)
        key = (self.obstacle_version, len(obstacles))
        if key != self.obstacle_key:
            self.planner.set_obstacles(obstacles)
            if self.lloyd is not None:
                self.lloyd.set_obstacles(obstacles)
            self.obstacle_key = key
        if self.baseline.mode != 'pdf':
            self.answer_baseline(msg, view, mixture)
            return
        decision = self.planner.step(
            view.positions_by_id[self.auv_id], time_s, peers=PeerIndex(view.peers_m),
            previous_peers=PeerIndex(view.previous_peers_m), current_mps=current,
            steered_by_id=view.steered_by_id)
        terms = decision.terms
        gradient = terms.gradient
        self.publisher.publish(heading_command_cdr(
            stamp=msg.stamp, auv_id=self.auv_id, step=msg.step,
            heading_rad=float(decision.heading_rad),
            speed_mps=float(self.planner.params.speed_mps), gradient=gradient,
            attraction_gradient=terms.attraction_gradient,
            obstacle_gradient=terms.obstacle_gradient,
            repulsion_gradient=terms.repulsion_gradient, flow_gradient=terms.flow_gradient,
            escaping=bool(decision.escaping)))
        self.answered += 1

    def answer_baseline(self, msg: FleetPayload, view: FleetView,
                        mixture: GaussianMixture) -> None:
        """Publish a baseline's command (pdf_planner.core.baselines): station or Lloyd.

        Lloyd partitions among the steered AUVs: an unsteered one's cell goes to the others.
        """
        own = view.positions_by_id[self.auv_id]
        if self.home_m is None:
            self.home_m = own.copy()
        settings, speed_max = self.baseline, self.planner.params.speed_mps
        steering = np.zeros(2)
        obstacle_gradient = np.zeros(2)
        if self.lloyd is not None:
            ids = msg.auv_id[view.rows]
            steered = ~msg.stale[view.rows]
            steered[view.own] = True
            order = np.flatnonzero(steered)[np.argsort(ids[steered], kind='stable')]
            centroid = self.lloyd.centroid(
                int(np.flatnonzero(order == view.own)[0]),
                np.column_stack([msg.x[view.rows], msg.y[view.rows]])[order], mixture)
            obstacle_gradient = self.planner.field.obstacle(own)[1]
            steering = lloyd_steering(own, centroid, obstacle_gradient)
            _, speed = approach(own, centroid, speed_max_mps=speed_max,
                                time_constant_s=settings.time_constant_s)
            heading = (math.atan2(steering[1], steering[0]) if np.any(steering)
                       else self.planner.last_heading_rad)
        else:
            heading, speed = approach(own, self.home_m, speed_max_mps=speed_max,
                                      time_constant_s=settings.time_constant_s)
        self.planner.last_heading_rad = heading
        self.publisher.publish(heading_command_cdr(
            stamp=msg.stamp, auv_id=self.auv_id, step=msg.step, heading_rad=float(heading),
            speed_mps=float(speed), gradient=-steering,
            attraction_gradient=-steering - obstacle_gradient,
            obstacle_gradient=obstacle_gradient))
        self.answered += 1


def main(args: list[str] | None = None) -> None:
    """Run one planner until shutdown; exit 1 with the reason for a bad scenario."""
    run_nodes('planner', lambda: [PlannerNode()], args=args)
