"""The simulator's lockstep barrier: waits for every live planner, then gives up on stale ones."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pdf_planner.core.simulation.lockstep import LockstepBarrier, StepPacer


def barrier(count: int = 3) -> LockstepBarrier:
    return LockstepBarrier(auv_count=count, initial_course_rad=np.zeros(count), speed_mps=2.0)


def test_complete_only_when_every_active_planner_answered():
    lock = barrier()
    active = np.array([True, True, False])
    lock.begin_step(0, deadline_s=10.0)
    assert not lock.complete(active)
    assert lock.record(auv_id=0, step=0, course_rad=1.0, speed_mps=2.0).accepted
    assert not lock.complete(active)
    assert lock.record(auv_id=1, step=0, course_rad=-1.0, speed_mps=1.5).accepted
    assert lock.complete(active)
    np.testing.assert_allclose(lock.course_rad, [1.0, -1.0, 0.0])
    np.testing.assert_allclose(lock.speed_mps, [2.0, 1.5, 2.0])


def test_bad_answers_are_refused_with_a_reason():
    lock = barrier()
    lock.begin_step(4, deadline_s=10.0)
    assert 'unknown auv_id' in lock.record(auv_id=7, step=4, course_rad=0.0, speed_mps=2.0).reason
    behind = lock.record(auv_id=0, step=3, course_rad=0.0, speed_mps=2.0)
    assert 'open step is 4' in behind.reason and behind.out_of_step
    assert 'invalid' in lock.record(auv_id=0, step=4, course_rad=np.nan, speed_mps=2.0).reason
    assert 'invalid' in lock.record(auv_id=0, step=3, course_rad=0.0, speed_mps=-1.0).reason
    assert lock.record(auv_id=0, step=4, course_rad=0.5, speed_mps=2.0).accepted
    assert 'twice' in lock.record(auv_id=0, step=4, course_rad=0.9, speed_mps=2.0).reason
    assert lock.course_rad[0] == 0.5


def test_late_planner_goes_stale_keeps_its_command_and_comes_back():
    lock = barrier(2)
    active = np.ones(2, dtype=bool)
    lock.begin_step(0, deadline_s=1.0)
    lock.record(auv_id=0, step=0, course_rad=0.2, speed_mps=2.0)
    lock.record(auv_id=1, step=0, course_rad=0.7, speed_mps=2.0)
    lock.begin_step(1, deadline_s=2.0)
    lock.record(auv_id=0, step=1, course_rad=0.3, speed_mps=2.0)
    assert lock.expire(1.5, active) == []
    assert lock.expire(2.5, active) == [1]
    assert lock.complete(active)
    assert lock.course_rad[1] == 0.7
    lock.begin_step(2, deadline_s=3.0)
    lock.record(auv_id=0, step=2, course_rad=0.3, speed_mps=2.0)
    assert lock.complete(active)
    answer = lock.record(auv_id=1, step=2, course_rad=0.9, speed_mps=2.0)
    assert answer.accepted and 'back' in answer.reason
    lock.begin_step(3, deadline_s=4.0)
    lock.record(auv_id=0, step=3, course_rad=0.3, speed_mps=2.0)
    assert not lock.complete(active)


def test_stale_planner_one_step_behind_is_waited_for_again():
    """A stale planner only slower than the others loses every race for the open step: its
    answer to the step before brings it back, and the barrier waits for it from then on."""
    lock = barrier(2)
    active = np.ones(2, dtype=bool)
    lock.begin_step(0, deadline_s=1.0)
    lock.record(auv_id=0, step=0, course_rad=0.2, speed_mps=2.0)
    assert lock.expire(1.5, active) == [1]
    lock.begin_step(1, deadline_s=2.0)
    lock.record(auv_id=0, step=1, course_rad=0.3, speed_mps=2.0)
    lock.begin_step(2, deadline_s=3.0)
    too_old = lock.record(auv_id=1, step=0, course_rad=0.9, speed_mps=2.0)
    assert not too_old.accepted and not too_old.rejoined and lock.stale[1]
    answer = lock.record(auv_id=1, step=1, course_rad=0.9, speed_mps=2.0)
    assert not answer.accepted and answer.rejoined and 'back' in answer.reason
    assert lock.course_rad[1] == 0.0                  # the late command itself is dropped
    lock.record(auv_id=0, step=2, course_rad=0.3, speed_mps=2.0)
    assert not lock.complete(active)
    assert lock.record(auv_id=1, step=2, course_rad=0.8, speed_mps=2.0).accepted
    assert lock.complete(active) and lock.course_rad[1] == 0.8
    live = lock.record(auv_id=0, step=1, course_rad=0.1, speed_mps=2.0)
    assert not live.rejoined and 'open step is 2' in live.reason


def test_pacer_holds_fast_steps_to_the_real_time_factor():
    pacer = StepPacer(step_s=1.0, max_real_time_factor=100.0)     # a step per 10 ms at most
    first = pacer.next_due(50.0)
    assert first <= 50.0                                          # the first goes out at once
    dues = [pacer.next_due(50.0) for _ in range(5)]               # planners answer instantly
    np.testing.assert_allclose(np.diff([first] + dues), 0.01)


def test_pacer_lets_a_late_step_out_at_once_without_a_catch_up_burst():
    pacer = StepPacer(step_s=1.0, max_real_time_factor=100.0)
    pacer.next_due(0.0)
    assert pacer.next_due(3.0) <= 3.0                             # a 3 s stall: out at once
    assert pacer.next_due(3.0) == pytest.approx(3.0)              # one quick step, then paced
    assert pacer.next_due(3.0) == pytest.approx(3.01)


def test_unpaced_steps_are_always_due_and_bad_factors_are_refused():
    pacer = StepPacer(step_s=1.0, max_real_time_factor=0.0)
    assert all(pacer.next_due(now) <= now for now in (0.0, 0.0, 0.001, 5.0))
    for factor in (-1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match='max_real_time_factor'):
            StepPacer(step_s=1.0, max_real_time_factor=factor)
    with pytest.raises(ValueError, match='step_s'):
        StepPacer(step_s=0.0, max_real_time_factor=10.0)


def test_the_open_steps_deadline_moves_and_no_other_steps():
    """A replan step opens with a long deadline, cut to the usual one once its goal PDF is out:
    only the open step's, never a later step's by a snapshot that came late."""
    lock = barrier(2)
    active = np.ones(2, dtype=bool)
    lock.begin_step(5, deadline_s=300.0)
    lock.record(auv_id=0, step=5, course_rad=0.2, speed_mps=2.0)
    assert lock.expire(10.0, active) == []
    assert lock.set_deadline(5, 12.0)
    assert lock.expire(11.0, active) == []
    assert lock.expire(12.5, active) == [1]
    lock.begin_step(6, deadline_s=20.0)
    assert not lock.set_deadline(5, 14.0)
    assert lock.expire(15.0, active) == []                        # AUV 0 is waited for still
    assert lock.expire(20.5, active) == [0]


def answer_each(lock: LockstepBarrier, step: int, auv_ids: list[int]) -> None:
    for auv_id in auv_ids:
        assert lock.record(auv_id=auv_id, step=step, course_rad=0.5, speed_mps=2.0).accepted


def test_the_steps_integrated_on_a_stale_planners_last_command_are_counted_for_its_auv():
    lock = barrier()
    all_active = np.ones(3, dtype=bool)
    lock.begin_step(0, deadline_s=10.0)
    answer_each(lock, 0, [0, 1, 2])
    assert lock.complete(all_active)
    lock.integrated(all_active)
    assert lock.unanswered_steps.tolist() == [0, 0, 0]

    lock.begin_step(1, deadline_s=10.0)
    answer_each(lock, 1, [0, 1])
    assert not lock.complete(all_active)
    assert lock.expire(11.0, all_active) == [2]
    assert lock.complete(all_active)
    lock.integrated(all_active)

    auv_1_stopped = np.array([True, False, True])   # an inactive AUV does not move: no count
    lock.begin_step(2, deadline_s=20.0)
    answer_each(lock, 2, [0])
    assert lock.complete(auv_1_stopped)
    lock.integrated(auv_1_stopped)

    lock.begin_step(3, deadline_s=30.0)
    answer_each(lock, 3, [0, 2])                    # AUV 2's planner is back
    assert not lock.stale.any()
    lock.integrated(auv_1_stopped)
    assert lock.unanswered_steps.tolist() == [0, 0, 2]
