"""Tests of the planner's space-time cache of the eq.-20 current."""
from __future__ import annotations

import numpy as np
import pytest

from pdf_planner.core.ocean.windows import (REACH_MARGIN, CurrentCacheSettings,
                                            CurrentWindowClient, plan_window, window_index)
from pdf_planner.core.scenario import (Roi, ScenarioError, default_scenario_path, load_scenario,
                                       scenario_from_mapping)

ROI = Roi(length_x_m=90000.0, length_y_m=82510.0)
SETTINGS = CurrentCacheSettings(horizon_s=600.0, grid_points=4)


def linear_field(x, y, t):
    return 0.1 + 2e-6 * x - 1e-6 * y + 1e-4 * t, -0.2 + 3e-6 * y + 5e-5 * t


def test_window_interpolates_a_linear_field_exactly_and_covers_the_reach():
    point = np.array([30000.0, 40000.0])
    plan = plan_window(2, point, 1500.0, start_s=0.0, settings=SETTINGS, speed_mps=2.0,
                       roi=ROI)
    assert plan.ts.tolist() == [1200.0, 1800.0]
    x, y, t = plan.query_points()
    assert len(x) == 4 * 4 * 2
    window = plan.window(*linear_field(x, y, t))
    rng = np.random.default_rng(1)
    reach = 2.0 * (1800.0 - 1500.0)           # where the AUV can be by the window's end
    for _ in range(20):
        angle, distance = rng.uniform(0, 2 * np.pi), rng.uniform(0, reach)
        where = point + distance * np.array([np.cos(angle), np.sin(angle)])
        when = rng.uniform(1200.0, 1800.0)
        assert window.covers(where, when)
        np.testing.assert_allclose(window.at(where, when), linear_field(*where, when),
                                   rtol=1e-9, atol=1e-12)
        assert window.at_if_covered(*where.tolist(), when) == window.at(where, when)
    assert not window.covers(point, 1900.0)
    assert window.at_if_covered(*point.tolist(), 1900.0) is None
    outside = point + [REACH_MARGIN * 2.0 * 600.0 + 10.0, 0.0]
    assert not window.covers(outside, 1500.0)
    assert window.at_if_covered(*outside.tolist(), 1500.0) is None


def test_window_is_clipped_to_the_roi_and_answers_are_checked():
    plan = plan_window(0, np.array([100.0, 82000.0]), 0.0, start_s=0.0, settings=SETTINGS,
                       speed_mps=2.0, roi=ROI)
    assert plan.xs[0] == 0.0 and plan.ys[-1] == ROI.length_y_m
    with pytest.raises(ValueError, match='expected 32 values'):
        plan.window(np.zeros(31), np.zeros(32))
    with pytest.raises(ValueError, match='NaN'):
        plan.window(np.full(32, np.nan), np.zeros(32))


def test_window_index_and_settings():
    assert window_index(0.0, start_s=0.0, horizon_s=600.0) == 0
    assert window_index(599.9, start_s=0.0, horizon_s=600.0) == 0
    assert window_index(600.0, start_s=0.0, horizon_s=600.0) == 1
    scenario = load_scenario(default_scenario_path())
    assert CurrentCacheSettings.from_scenario(scenario).horizon_s > 0.0
    raw = dict(scenario.raw)
    raw['planner'] = dict(raw['planner'], current_grid_points=1)
    with pytest.raises(ScenarioError, match='planner.current_grid_points'):
        CurrentCacheSettings.from_scenario(scenario_from_mapping(raw))


class FakeService:
    """The current service as the client sees it: up or not, and the requests sent."""

    def __init__(self) -> None:
        self.up = True
        self.sent: list = []

    def send(self, plan) -> bool:
        if self.up:
            self.sent.append(plan)
        return self.up


def client(service: FakeService, clock: list[float]) -> CurrentWindowClient:
    return CurrentWindowClient(SETTINGS, start_s=0.0, end_s=3600.0, speed_mps=2.0, roi=ROI,
                               send=service.send, current_timeout_s=5.0, request_timeout_s=2.0,
                               clock=lambda: clock[0])


def answer(windows: CurrentWindowClient, plan) -> str | None:
    return windows.answered(plan, *linear_field(*plan.query_points()))


def test_a_window_is_asked_for_once_and_serves_its_steps_then_the_next_is_prefetched():
    service, clock = FakeService(), [0.0]
    windows = client(service, clock)
    point = np.array([30000.0, 40000.0])
    assert windows.current_at(point, 10.0) is None
    assert windows.current_at(point, 11.0) is None and len(service.sent) == 1
    assert answer(windows, service.sent[0]) is None
    np.testing.assert_allclose(windows.current_at(point, 12.0), linear_field(*point, 12.0))
    assert len(service.sent) == 1                       # no new request in the first half
    windows.current_at(point, 301.0)                    # half-way: window 1 asked for ahead
    assert [plan.index for plan in service.sent] == [0, 1]


def test_an_unanswered_or_refused_request_is_sent_again_after_its_timeout():
    service, clock = FakeService(), [0.0]
    windows = client(service, clock)
    service.up = False
    assert windows.current_at(np.array([1000.0, 1000.0]), 0.0) is None
    assert service.sent == []
    service.up = True
    windows.retry()                                     # never sent: sent now
    assert len(service.sent) == 1
    windows.retry()                                     # in flight: not yet again
    clock[0] = 2.5
    windows.retry()                                     # unanswered for 2.5 s: again
    assert len(service.sent) == 2
    windows.refused(service.sent[-1])
    windows.retry()
    assert len(service.sent) == 3
    with pytest.raises(ValueError, match='expected 32 values'):
        windows.answered(service.sent[-1], [0.0], [0.0])


def waiting_for_window_1(clock: list[float]):
    """A client holding window 0 whose step at 700 s waits for window 1 (asked for, not
    answered), with its service and the AUV's point."""
    service = FakeService()
    windows = client(service, clock)
    point = np.array([30000.0, 40000.0])
    windows.current_at(point, 10.0)
    answer(windows, service.sent[0])
    assert windows.current_at(point, 700.0) is None
    return windows, service, point


def test_a_silent_service_is_replaced_by_the_last_window_after_the_timeout_then_taken_back():
    clock = [0.0]
    windows, service, point = waiting_for_window_1(clock)
    assert windows.fallback(point, 700.0) == (None, None)
    clock[0] = 5.5
    current, message = windows.fallback(point, 700.0)
    np.testing.assert_allclose(current, linear_field(*point, 600.0))    # clamped to window 0
    assert 'current service silent for 5.5 s: planning on the cached window 0' in message
    assert windows.fallback(point, 701.0)[1] is None    # the outage is said once
    assert 'current service back: window 1' in answer(windows, service.sent[-1])


def test_a_step_served_from_a_window_ends_the_wait_so_the_next_wait_counts_afresh():
    clock = [0.0]
    windows, _, point = waiting_for_window_1(clock)
    clock[0] = 4.0
    assert windows.fallback(point, 700.0) == (None, None)    # waiting since 4.0 s
    assert windows.current_at(point, 12.0) is not None       # a step served: the wait is over
    clock[0] = 9.5                                            # 5.5 s after the first wait began
    assert windows.fallback(point, 700.0) == (None, None)    # a new wait, since 9.5 s
    clock[0] = 15.0
    current, message = windows.fallback(point, 700.0)
    assert current is not None and 'silent for 5.5 s' in message
