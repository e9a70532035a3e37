"""mixture_optimizer node: optimizes the eq. 9 weights, latches goal-PDF snapshots on /clock."""
from __future__ import annotations

import math
import threading
import time
from collections import deque
from pathlib import Path

import numpy as np
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from pdf_planner.support.cache import cache_directory
from pdf_planner.core.detection.coverage import CoverageModel, parse_track_detection
from pdf_planner.core.simulation.lockstep import StepTiming
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.detection.optimizer import (collocation_phi, optimize_schedule,
                                                  replan_schedule)
from pdf_planner.core.detection.optimizer_settings import (OptimizerSettings, is_multiple,
                                                           replan_times)
from pdf_planner.core.detection.results import (OptimizationResult, cache_key, load_result,
                                                save_result)
from pdf_planner.core.detection.reachability import FleetStart, mission_probability
from pdf_planner.core.scenario import ScenarioError, default_scenario_path, load_scenario
from pdf_planner.msgs.fleet import decode_fleet_arrays, decode_fleet_state
from pdf_planner.msgs.mixture import encode_mixture
from pdf_planner.msgs.time import seconds_of, stamp_of
from pdf_planner.nodes import topics
from pdf_planner.nodes.executors import run_nodes
from pdf_planner_msgs.msg import FleetState, GaussianMixture as GaussianMixtureMsg

COLLOCATION_MATCH_S = 1e-6
"""A snapshot this close to a collocation time t_k is that t_k's (and carries its P_t)."""


class _Stopped(Exception):
    """Raised inside the optimization when the node is being destroyed."""


class MixtureOptimizerNode(Node):
    """Solves NLP 10-12 for the scenario (with optimizer.reachability, the NLP reachable from the
    deployment; with optimizer.objective mission, the schedule the fleet detects most with over
    the mission: core.reachability) or loads the cached solution, then publishes the PDF.

    Snapshots go to topics.GOAL_PDF (latched, topics.SNAPSHOTS): one at every multiple of
    snapshot_period_s of simulated time, each valid until the next, and each published
    topics.SNAPSHOTS_AHEAD periods ahead: when the optimization ends, those of the latest
    /clock's period (t_0's if none yet) and of the SNAPSHOTS_AHEAD next; whenever simulated
    time enters a period, those of the SNAPSHOTS_AHEAD after it not out yet. So the planners
    hold a period's snapshot when their steps reach it, and no step waits for this node's
    answer to a /clock (4 ms each, 540 times in the paper's 9 h, before) nor for its executor's
    turn to take the snapshot (topics.SNAPSHOTS_AHEAD). A solution is
    cached under the hash of the scenario sections it depends on
    (core.detection.results.cache_key), so a rerun starts at once.

    With optimizer.replan_period_s the snapshot at each replan time t_r waits for the
    fleet state of t_r: the reachable NLP (and the mission objective's choice) is solved again
    from the active AUVs' positions over the later collocation times
    (core.optimizer.replan_schedule, in a worker thread), and that
    snapshot and the later ones come from the new plan; from the old one if the replan fails,
    so the fleet never waits in vain. No snapshot is published ahead into a period a replan
    still may change (at or after a replan waited for). Replans are not cached.
    """

    def __init__(self, **kwargs) -> None:
        """Declare the parameters, validate the scenario, load the cached solution or start the
        optimization thread.

        Raises:
            ScenarioError: for a scenario that cannot be used, naming the field.
        """
        super().__init__('mixture_optimizer', **kwargs)
        scenario_path = self.declare_parameter(
            'scenario', str(default_scenario_path()),
            ParameterDescriptor(description='path of the scenario YAML')).value
        self.period_s = float(self.declare_parameter(
            'snapshot_period_s', 60.0,
            ParameterDescriptor(description='[s] simulated time between goal-PDF snapshots',
                                floating_point_range=[FloatingPointRange(
                                    from_value=1e-3, to_value=1e6)])).value)
        cache_dir = self.declare_parameter(
            'cache_dir', str(cache_directory('optimized_weights')),
            ParameterDescriptor(description='directory of solutions keyed by the hash of what '
                                            'they depend on; empty: no cache')).value
        self.scenario = load_scenario(scenario_path)
        self.schedule = MixtureSchedule.from_scenario(self.scenario)
        self.settings = OptimizerSettings.from_scenario(self.scenario)
        self.cache_path = (Path(cache_dir) / f'weights_{cache_key(self.scenario)}.npz'
                           if cache_dir else None)
        self.replans = replan_times(self.scenario.time, self.settings.replan_period_s)
        for replan_s in self.replans.values():
            if not is_multiple(replan_s, self.period_s):
                raise ScenarioError(
                    f'optimizer.replan_period_s: puts a replan at t = {replan_s:g} s, not a '
                    f'multiple of the snapshot_period_s parameter ({self.period_s:g} s)')
        self.result: OptimizationResult | None = None
        self.coverage: CoverageModel | None = None
        self._phis: list[np.ndarray] | None = None      # collocation_phi of each t_k, once
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self._latest_clock_s: float | None = None
        self._published: deque[int] = deque(maxlen=topics.SNAPSHOTS.depth)
        """The periods last published, by index."""
        self._pending_replans = dict(self.replans)      # {step: t_r} whose state is to come
        self._replanning_s: float | None = None         # t_r of the replan under way
        self._replanner: threading.Thread | None = None
        self._timing = StepTiming.from_scenario(self.scenario)
        self.publisher = self.create_publisher(GaussianMixtureMsg, topics.GOAL_PDF,
                                               topics.SNAPSHOTS)
        self.create_subscription(Clock, topics.CLOCK, self._on_clock,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        if self.replans:
            self.create_subscription(FleetState, topics.FLEET_STATE, self._on_fleet,
                                     topics.STEPPED, raw=True)
        cached = self._load_cached()
        if cached is not None:
            parse_track_detection(self.scenario)        # validated all the same
            self._worker = None
            self._publish_result(cached, f'loaded from {self.cache_path}')
            return
        self.coverage = CoverageModel.from_scenario(self.scenario)
        self.get_logger().info(
            f'optimizing {self.schedule.component_count} weights at '
            f'{self.schedule.collocation_count} collocation times for {self.scenario.name}')
        self._worker = threading.Thread(target=self._optimize, daemon=True)
        self._worker.start()

    def _load_cached(self) -> OptimizationResult | None:
        """The cached solution for this scenario, None (a bad file logged) to optimize."""
        if self.cache_path is None or not self.cache_path.is_file():
            return None
        try:
            result = load_result(self.cache_path, self.schedule)
        except ValueError as error:
            self.get_logger().warning(f'ignoring the cached solution: {error}')
            return None
        return result

    def _progress(self, index: int, count: int, optimized: float, uniform: float) -> None:
        """Log one finished collocation time; abort if the node is going away."""
        if self._stopping.is_set():
            raise _Stopped
        self.get_logger().info(f't_{index + 1}/{count}: P_t = {optimized:.6f} '
                               f'(uniform weights {uniform:.6f})')

    def _collocation_phis(self) -> list[np.ndarray]:
        """collocation_phi of every t_k, computed once for the node (the initial solve and every
        replan use them; with a cached solution, at the first replan).

        Raises:
            _Stopped: if the node is going away.
        """
        if self._phis is None:
            if self.coverage is None:
                self.coverage = CoverageModel.from_scenario(self.scenario)
            phis = []
            for index in range(self.schedule.collocation_count):
                if self._stopping.is_set():
                    raise _Stopped
                phis.append(collocation_phi(self.schedule, self.coverage, index))
            self._phis = phis
        return self._phis

    def _optimize(self) -> None:
        """Worker thread: solve, then publish the first snapshot."""
        try:
            result = optimize_schedule(self.schedule, self.coverage, settings=self.settings,
                                       rng=np.random.default_rng(self.scenario.seed),
                                       progress=self._progress,
                                       phis=self._collocation_phis() if self.replans else None)
        except _Stopped:
            return
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as error:
            self.get_logger().error(f'optimization failed, no goal PDF published: {error}')
            return
        if self.cache_path is not None:
            try:
                save_result(result, self.cache_path)
            except OSError as error:
                self.get_logger().warning(f'cannot cache the solution at {self.cache_path}: '
                                          f'{error}')
        self._publish_result(result, f'optimized in {result.elapsed_s:.2f} s')

    def _publish_result(self, result: OptimizationResult, origin: str) -> None:
        """Log the solution and where it comes from, keep it and publish the snapshot at the
        latest /clock time and the next periods' (_publish_ahead)."""
        self.get_logger().info(
            f'{origin}: time-integrated P_t '
            f'{result.time_integrated_probability:.6f} against '
            f'{result.uniform_time_integrated_probability:.6f} with uniform weights')
        with self._lock:
            self.result = result
            start_s = (self._latest_clock_s if self._latest_clock_s is not None
                       else self.scenario.time.start_s)
            self._publish(start_s)
            self._published.append(self._period_index(start_s))
            self._publish_ahead(self._period_index(start_s))

    def _on_clock(self, msg: Clock) -> None:
        """Publish a snapshot whenever simulated time enters another period (but the one of a
        replan time, which waits for its replan).

        A time outside the mission [t_0, t_f] is ignored, and a period is told by its start,
        not by a time to wait for: a /clock from elsewhere at another time costs one snapshot,
        and the simulator's next one publishes the snapshot of its own period again.
        """
        now_s = seconds_of(msg.clock)
        span = self.scenario.time
        if not span.start_s <= now_s <= span.end_s:
            self.get_logger().warning(f'ignored a /clock at {now_s:g} s, outside the mission '
                                      f'[{span.start_s:g}, {span.end_s:g}] s',
                                      throttle_duration_sec=5.0)
            return
        with self._lock:
            self._latest_clock_s = now_s
            self._publish_due()

    def _publish_due(self) -> None:
        """Publish the snapshot of the latest /clock's period unless it is out already or waits
        for the replan at its start, then the next periods' (_publish_ahead) (lock held)."""
        if self.result is None or self._latest_clock_s is None:
            return
        index = self._period_index(self._latest_clock_s)
        if index not in self._published and not self._replan_awaited(index, index):
            self._publish(index * self.period_s)
            self._published.append(index)
        self._publish_ahead(index)

    def _publish_ahead(self, index: int) -> None:
        """Publish the snapshots of the topics.SNAPSHOTS_AHEAD periods after period index that
        are not out already, up to the first that starts after the mission or that a replan
        awaited from period index on may change (lock held)."""
        for ahead in range(index + 1, index + 1 + topics.SNAPSHOTS_AHEAD):
            if (ahead * self.period_s > self.scenario.time.end_s
                    or self._replan_awaited(index, ahead)):
                return
            if ahead not in self._published:
                self._publish(ahead * self.period_s)
                self._published.append(ahead)

    def _replan_awaited(self, first: int, last: int) -> bool:
        """Whether a replan still to come or under way starts a period first..last (lock
        held)."""
        return any(
            replan_s is not None and first * self.period_s - COLLOCATION_MATCH_S <= replan_s
            <= last * self.period_s + COLLOCATION_MATCH_S
            for replan_s in [*self._pending_replans.values(), self._replanning_s])

    def _on_fleet(self, data: bytes) -> None:
        """Start the replan from a fleet state at a replan time, in a worker thread (the executor
        goes on); without a solution yet, or with a replan still under way (the simulator gave
        up waiting for it), the current plan's snapshot goes out instead."""
        try:
            msg = decode_fleet_state(data)
        except ValueError as error:
            self.get_logger().warning(f'dropped a FleetState: {error}')
            return
        if msg.step not in self._pending_replans:
            return
        problem = self._timing.refusal(msg.step, seconds_of(msg.stamp))
        try:
            fleet = decode_fleet_arrays(msg)
        except ValueError as error:
            problem = str(error)
        if problem:
            self.get_logger().warning(f'dropped a FleetState: {problem}')
            return
        with self._lock:
            replan_s = self._pending_replans.pop(msg.step)
            if self.result is None or self._replanning_s is not None:
                busy = (f'the replan at t = {self._replanning_s:g} s is still under way'
                        if self._replanning_s is not None else 'no solution yet')
                self.get_logger().warning(f'no replan at t = {replan_s:g} s: {busy}')
                self._publish_due()
                return
            self._replanning_s = replan_s
            plan = self.result
        start = FleetStart(positions_m=fleet.positions_m[fleet.active], time_s=replan_s,
                           speed_mps=self.settings.fleet_start.speed_mps)
        self._replanner = threading.Thread(target=self._replan, args=(plan, start),
                                           daemon=True)
        self._replanner.start()

    def _replan(self, plan: OptimizationResult, start: FleetStart) -> None:
        """Worker thread: re-solve plan from start, log it, publish the snapshot at the replan
        time (or at the latest /clock's period, if the clock went past it) and the next periods'
        from the new plan, or from plan if the replan failed."""
        began = time.perf_counter()
        try:
            phis = self._collocation_phis()
            replanned = replan_schedule(plan, self.coverage, phis, start, settings=self.settings)
        except _Stopped:
            return
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as error:
            self.get_logger().error(f'replan at t = {start.time_s:g} s failed, the plan goes on '
                                    f'unchanged: {error}')
            replanned = plan
        else:
            self._log_replan(plan, replanned, start, time.perf_counter() - began)
        if self._stopping.is_set():
            return
        with self._lock:
            self.result = replanned
            self._replanning_s = None
            latest_s = self._latest_clock_s
            start_s = (start.time_s if latest_s is None
                       else max(start.time_s, self._period_start(latest_s)))
            self._published.clear()         # the new plan's snapshots replace the old one's
            self._publish(start_s)
            self._published.append(self._period_index(start_s))
            self._publish_ahead(self._period_index(start_s))

    def _log_replan(self, plan: OptimizationResult, replanned: OptimizationResult,
                    start: FleetStart, elapsed_s: float) -> None:
        """Log a replan: when, from how many AUVs, the mean P_t of the later collocation times
        the plan promised and the new one's, and how long it took."""
        later = plan.schedule.later_count(start.time_s)
        if not later:
            self.get_logger().info(f'no collocation time after t = {start.time_s:g} s: '
                                   'nothing to replan')
            return
        mission = ''
        if self.settings.mission_from is not None:
            coverage = self.coverage.with_sensor_count(len(start.positions_m))
            horizon = plan.schedule.after(start.time_s)
            before, after = (mission_probability(coverage, horizon, weights[-later:], start)
                             for weights in (plan.schedule.weights, replanned.schedule.weights))
            mission = f'; of the fleet moving there from its positions {before:.6f} -> {after:.6f}'
        self.get_logger().info(
            f'replanned at t = {start.time_s:g} s from {len(start.positions_m)} active AUVs in '
            f'{elapsed_s:.2f} s: mean P_t of the {later} later collocation times '
            f'{np.mean(plan.optimized_probability[-later:]):.6f} -> '
            f'{np.mean(replanned.optimized_probability[-later:]):.6f}{mission}')

    def _period_start(self, time_s: float) -> float:
        """Start of the snapshot period of time_s."""
        return self._period_index(time_s) * self.period_s

    def _period_index(self, time_s: float) -> int:
        """The number of the snapshot period of time_s (0 from t = 0)."""
        return math.floor(time_s / self.period_s)

    def _publish(self, time_s: float) -> None:
        """Publish the snapshot at time_s (lock held)."""
        assert self.result is not None
        schedule = self.result.schedule
        valid_until_s = (math.floor(time_s / self.period_s) + 1.0) * self.period_s
        matches = np.flatnonzero(np.abs(schedule.times_s - time_s) <= COLLOCATION_MATCH_S)
        index = int(matches[0]) if len(matches) else -1
        optimized = float(self.result.optimized_probability[index]) if index >= 0 else math.nan
        uniform = float(self.result.uniform_probability[index]) if index >= 0 else math.nan
        self.publisher.publish(encode_mixture(
            schedule.at(time_s), time_s=time_s, valid_until_s=valid_until_s,
            stamp=stamp_of(time_s),
            collocation_index=index, track_detection_probability=optimized,
            uniform_track_detection_probability=uniform))

    @property
    def optimizing(self) -> bool:
        """Whether the optimization thread is still running."""
        return self._worker is not None and self._worker.is_alive()

    def destroy_node(self) -> None:
        """Stop the optimization and replan threads (at their next collocation time; a replan's
        NLP runs to its end) and destroy the node."""
        self._stopping.set()
        for worker in (self._worker, self._replanner):
            if worker is not None:
                worker.join()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    """Run the node until shutdown; exit 1 with the reason for a bad scenario.

    The stock executor while the optimization thread runs, the fast one after (it then answers
    every /clock of the mission; see executors.fast_executor). A replan's thread runs beside the
    fast one, which is idle then (the fleet waits for the replan) and was not seen to slow it:
    1.8 s for the first replan of the paper's mission, on a loaded machine.
    """
    nodes: list[MixtureOptimizerNode] = []

    def make_nodes() -> list[MixtureOptimizerNode]:
        nodes.append(MixtureOptimizerNode())
        return nodes

    run_nodes('mixture_optimizer', make_nodes, args=args,
              stock_while=lambda: nodes[0].optimizing)


if __name__ == '__main__':
    main()
