"""mixture_optimizer node on a real rclpy executor: latched goal-PDF snapshots on the sim clock."""
from __future__ import annotations

import math
from contextlib import contextmanager

import numpy as np
import pytest
import rclpy
import yaml
from builtin_interfaces.msg import Time
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from pdf_planner.core.scenario import ScenarioError, default_scenario_path
from pdf_planner.nodes import topics
from pdf_planner.msgs.mixture import decode_mixture
from pdf_planner.nodes.mixture_optimizer import MixtureOptimizerNode, main
from pdf_planner_msgs.msg import FleetState, GaussianMixture as GaussianMixtureMsg
from interface_samples import fleet_state
from ros_helpers import ros_context, spin_until, spinning

PERIOD_S = 600.0


def small_raw() -> dict:
    """The paper's mission with 3 components, 3 collocation times and a coarse grid."""
    raw = yaml.safe_load(default_scenario_path().read_text(encoding='utf-8'))
    raw['mixture']['components'] = raw['mixture']['components'][:3]
    raw['mixture']['collocation_count'] = 3
    raw['track_detection'].update(grid_cells=[40, 36], heading_samples=8, speed_samples=2,
                                  start_stride=2)
    raw['optimizer']['random_starts'] = 2
    return raw


def write(tmp_path, raw: dict):
    path = tmp_path / 'scenario.yaml'
    path.write_text(yaml.safe_dump(raw), encoding='utf-8')
    return path


def make_node(context, path, cache_dir: str = '') -> MixtureOptimizerNode:
    return MixtureOptimizerNode(context=context, parameter_overrides=[
        Parameter('scenario', value=str(path)),
        Parameter('snapshot_period_s', value=PERIOD_S),
        Parameter('use_sim_time', value=True),
        Parameter('cache_dir', value=cache_dir)])


def check_distribution(msg: GaussianMixtureMsg) -> None:
    """A received snapshot is a valid mixture whose density integrates to 1 over W."""
    mixture = decode_mixture(msg)
    assert mixture.component_count == 3
    assert np.all(mixture.weights >= 0.0)
    assert mixture.weights.sum() == pytest.approx(1.0, abs=1e-12)
    _, _, values = mixture.grid(300, 300)
    cell = (msg.roi_x_max / 300) * (msg.roi_y_max / 300)
    assert values.sum() * cell == pytest.approx(1.0, abs=1e-3)
    assert msg.valid_until_s == pytest.approx(msg.time_s + PERIOD_S)


def clock_at(seconds: float) -> Clock:
    return Clock(clock=Time(sec=int(seconds), nanosec=0))


AHEAD = topics.SNAPSHOTS_AHEAD


def periods(first: int, last: int) -> list[float]:
    """The start times of snapshot periods first..last [s]."""
    return [index * PERIOD_S for index in range(first, last + 1)]


@contextmanager
def optimizer_with_probe(tmp_path, raw: dict | None = None, *, first_count: int = AHEAD + 1):
    """The optimizer on raw (default the small scenario) and a probe node that publishes /clock
    and keeps the snapshots received, spinning, the first first_count snapshots in (t_0's and
    the AHEAD next periods', without a replan in between)."""
    path = write(tmp_path, small_raw() if raw is None else raw)
    with ros_context() as context:
        optimizer = make_node(context, path)
        probe = rclpy.create_node('goal_pdf_probe', context=context)
        received: list[GaussianMixtureMsg] = []
        probe.create_subscription(GaussianMixtureMsg, topics.GOAL_PDF, received.append,
                                  topics.SNAPSHOT_INPUT)
        clock = probe.create_publisher(Clock, topics.CLOCK, 10)
        with spinning(context, optimizer, probe) as executor:
            assert spin_until(executor, lambda: len(received) == first_count, timeout_s=60.0)
            assert not spin_until(executor, lambda: len(received) > first_count, timeout_s=0.3)
            yield context, optimizer, received, clock, executor


def test_snapshots_go_out_periods_ahead_of_the_clock_and_reach_late_joiners(tmp_path):
    """The solution's first snapshots are t_0's and the AHEAD next periods'; each /clock in a
    new period brings the one AHEAD periods after it (the others are out already), a jump all
    of them; a late joiner gets the last AHEAD + 1."""
    assert 1 <= AHEAD < 17      # the jump below lands past what is out already
    with optimizer_with_probe(tmp_path) as (context, optimizer, received, clock, executor):
        assert [msg.time_s for msg in received] == periods(0, AHEAD)
        first = received[0]
        assert (first.time_s, first.collocation_index) == (0.0, -1)
        assert math.isnan(first.track_detection_probability)
        check_distribution(first)

        for seconds, expected in [(650.0, AHEAD + 2), (10800.0, 2 * AHEAD + 3),
                                  (10850.0, 2 * AHEAD + 3), (11450.0, 2 * AHEAD + 4)]:
            clock.publish(clock_at(seconds))
            assert spin_until(executor, lambda: optimizer._latest_clock_s == seconds
                              and len(received) == expected, timeout_s=10.0), seconds
        assert [msg.time_s for msg in received] == (periods(0, AHEAD + 1)
                                                    + periods(18, 19 + AHEAD))
        for msg in received:
            check_distribution(msg)
        by_time = {msg.time_s: msg for msg in received}
        at_t1 = by_time[10800.0]
        assert at_t1.collocation_index == 0
        assert at_t1.stamp.sec == 10800
        result = optimizer.result
        np.testing.assert_allclose(at_t1.weights, result.schedule.weights[0])
        assert at_t1.track_detection_probability == pytest.approx(
            result.optimized_probability[0])
        assert (at_t1.track_detection_probability
                >= at_t1.uniform_track_detection_probability > 0.0)
        assert by_time[11400.0].collocation_index == -1

        late = rclpy.create_node('late_joiner', context=context)
        latched: list[GaussianMixtureMsg] = []
        late.create_subscription(GaussianMixtureMsg, topics.GOAL_PDF, latched.append,
                                 topics.SNAPSHOT_INPUT)
        executor.add_node(late)
        assert spin_until(executor, lambda: len(latched) == AHEAD + 1, timeout_s=10.0)
        assert [msg.time_s for msg in latched] == periods(19, 19 + AHEAD)
        executor.remove_node(late)
        late.destroy_node()


def test_a_clock_from_elsewhere_costs_snapshots_and_does_not_silence_the_node(tmp_path):
    """A /clock outside the mission is ignored; one at another time of it is answered with that
    period's snapshot and the next ones, and the simulator's next /clock gets its own period's
    and the next ones again; none goes out ahead beyond the mission's end (32400 s)."""
    with optimizer_with_probe(tmp_path) as (_, _, received, clock, executor):
        for seconds, new in [(1e9, []), (30000.0, periods(50, 54)), (650.0, periods(1, AHEAD + 1)),
                             (700.0, []), (1250.0, periods(AHEAD + 2, AHEAD + 2)),
                             (32400.0, periods(54, 54))]:
            count = len(received)
            clock.publish(clock_at(seconds))
            assert spin_until(executor, lambda: len(received) == count + len(new),
                              timeout_s=10.0), seconds
            assert not spin_until(executor, lambda: len(received) > count + len(new),
                                  timeout_s=0.3), seconds
            assert [msg.time_s for msg in received[count:]] == new, seconds


def solved(context, path, cache_dir: str) -> tuple[MixtureOptimizerNode, GaussianMixtureMsg]:
    """A node on path with cache_dir, once it has published its first snapshot (then destroyed)."""
    optimizer = make_node(context, path, cache_dir)
    probe = rclpy.create_node('goal_pdf_probe', context=context)
    received: list[GaussianMixtureMsg] = []
    probe.create_subscription(GaussianMixtureMsg, topics.GOAL_PDF, received.append,
                              topics.LATCHED_INPUT)
    with spinning(context, optimizer, probe) as executor:
        assert spin_until(executor, lambda: bool(received), timeout_s=60.0)
    return optimizer, received[0]


def test_a_solution_is_cached_and_reused_and_a_bad_cache_file_is_ignored(tmp_path):
    path = write(tmp_path, small_raw())
    cache = tmp_path / 'cache'
    with ros_context() as context:
        first, first_snapshot = solved(context, path, str(cache))
        files = list(cache.glob('weights_*.npz'))
        assert len(files) == 1
        again, again_snapshot = solved(context, path, str(cache))
        assert again._worker is None                          # nothing was optimized
        np.testing.assert_array_equal(again.result.schedule.weights,
                                      first.result.schedule.weights)
        np.testing.assert_array_equal(again.result.optimized_probability,
                                      first.result.optimized_probability)
        assert list(again_snapshot.weights) == list(first_snapshot.weights)

        other = small_raw()
        other['optimizer']['random_starts'] = 3               # another key: solved anew
        (tmp_path / 'other').mkdir()
        solved(context, write(tmp_path / 'other', other), str(cache))
        assert len(list(cache.glob('weights_*.npz'))) == 2

        files[0].write_bytes(b'not an npz file')
        recomputed, _ = solved(context, path, str(cache))
        assert recomputed._worker is not None
        np.testing.assert_array_equal(recomputed.result.schedule.weights,
                                      first.result.schedule.weights)


@pytest.mark.parametrize('edit, message', [
    (lambda raw: raw['mixture']['components'][0]['key_frames'][0].update(
        covariance_m2=[[1.0, 3.0], [3.0, 1.0]]),
     r'mixture.components\[0\].key_frames\[0\].covariance_m2: not positive definite'),
    (lambda raw: raw['mixture']['components'][1]['key_frames'][1].update(
        mean_m=[95000.0, 1000.0]),
     r'mixture.components\[1\].key_frames\[1\].mean_m: .* outside the ROI'),
    (lambda raw: raw['mixture'].update(weights=[0.0, 0.0, 0.0]),
     'mixture.weights: cannot normalize'),
    (lambda raw: raw['mixture'].update(collocation_count=0),
     'mixture.collocation_count: must be >= 1'),
    (lambda raw: raw['track_detection'].update(required_detections=0),
     'track_detection.required_detections: must be >= 1'),
    (lambda raw: raw['track_detection'].update(track_duration_s=float('nan')),
     'track_detection.track_duration_s: must be finite'),
])
def test_bad_scenario_is_rejected_naming_the_field(tmp_path, edit, message):
    raw = small_raw()
    edit(raw)
    path = write(tmp_path, raw)
    with ros_context() as context:
        with pytest.raises(ScenarioError, match=message):
            make_node(context, path)


def test_main_exits_with_the_reason_for_a_bad_scenario(tmp_path, capsys):
    raw = small_raw()
    raw['mixture']['collocation_count'] = -3
    path = write(tmp_path, raw)
    with pytest.raises(SystemExit) as stopped:
        main(args=['--ros-args', '-p', f'scenario:={path}'])
    assert stopped.value.code == 1
    assert 'mixture.collocation_count: must be >= 1' in capsys.readouterr().err


@pytest.mark.parametrize('mode', [{'reachability': True}, {'objective': 'mission'}],
                         ids=['reachable', 'mission'])
def test_a_replan_waits_for_the_fleet_state_and_a_failed_one_keeps_the_plan(tmp_path, mode):
    """optimizer.replan_period_s, with the reachable NLP or the mission objective:
    the snapshot at a replan time goes out only once the fleet state of that time is in, from
    the plan solved again from it; a fleet state the NLP cannot start from (no active AUV) is
    logged and the old plan's snapshot goes out."""
    raw = small_raw()
    raw['optimizer'].update(replan_period_s=5400.0, **mode)
    east = [(auv_id, 58000.0 + 500.0 * auv_id, 17000.0) for auv_id in range(12)]
    between = round(5400.0 / PERIOD_S)     # the periods from one replan to the next
    assert AHEAD >= between                 # so that the ones ahead end at the replan
    with optimizer_with_probe(tmp_path, raw, first_count=between) as (
            context, optimizer, received, clock, executor):
        assert [msg.time_s for msg in received] == periods(0, between - 1)
        states = rclpy.create_node('fleet_probe', context=context)
        fleet = states.create_publisher(FleetState, topics.FLEET_STATE, topics.STEPPED_PUBLISHER)
        executor.add_node(states)
        plan = optimizer.result

        def snapshot_at(seconds: float, state: FleetState):
            clock.publish(clock_at(seconds))
            assert spin_until(executor, lambda: optimizer._latest_clock_s == seconds,
                              timeout_s=10.0)
            assert not spin_until(executor, lambda: len(received) > count, timeout_s=1.0)
            fleet.publish(state)
            assert spin_until(executor, lambda: len(received) >= count + between,
                              timeout_s=60.0)
            assert not spin_until(executor, lambda: len(received) > count + between,
                                  timeout_s=0.3)
            at_replan, *ahead = received[count:]
            first = round(seconds / PERIOD_S)
            assert [msg.time_s for msg in received[count:]] == periods(
                first, first + between - 1)     # up to the next replan's period
            for msg in ahead:
                np.testing.assert_allclose(msg.weights,
                                           optimizer.result.schedule.at(msg.time_s).weights)
            return at_replan

        count = len(received)
        failed = snapshot_at(5400.0, fleet_state(5400, east, active=False))
        assert optimizer.result is plan
        np.testing.assert_array_equal(failed.weights, plan.schedule.at(5400.0).weights)

        count = len(received)
        replanned = snapshot_at(16200.0, fleet_state(16200, east))
        new_plan = optimizer.result
        assert new_plan is not plan
        np.testing.assert_array_equal(new_plan.schedule.weights[0], plan.schedule.weights[0])
        np.testing.assert_allclose(replanned.weights, new_plan.schedule.at(16200.0).weights)
        if mode.get('reachability'):      # the old plan is beyond reach from the east
            assert not np.allclose(replanned.weights, plan.schedule.at(16200.0).weights,
                                   atol=0.05)
        check_distribution(replanned)

        count = len(received)
        clock.publish(clock_at(16900.0))        # all is out up to the next replan's period
        assert spin_until(executor, lambda: optimizer._latest_clock_s == 16900.0,
                          timeout_s=10.0)
        assert not spin_until(executor, lambda: len(received) > count, timeout_s=0.5)
        assert received[-1].time_s == 21600.0 - PERIOD_S
        executor.remove_node(states)
        states.destroy_node()


def test_a_replan_period_off_the_snapshot_periods_is_refused(tmp_path):
    raw = small_raw()
    raw['optimizer'].update(reachability=True, replan_period_s=900.0)   # snapshots every 600 s
    with ros_context() as context:
        with pytest.raises(ScenarioError, match='optimizer.replan_period_s: .* snapshot_period_s'):
            make_node(context, write(tmp_path, raw))
