"""The simulator's barrier on its own: the steps integrated without a planner's answer."""
from __future__ import annotations

import numpy as np

from pdf_planner.core.simulation.lockstep import LockstepBarrier


def answer(barrier: LockstepBarrier, step: int, auv_ids: list[int]) -> None:
    for auv_id in auv_ids:
        assert barrier.record(auv_id=auv_id, step=step, course_rad=0.5,
                              speed_mps=2.0).accepted


def test_the_steps_integrated_on_a_stale_planners_last_command_are_counted_for_its_auv():
    barrier = LockstepBarrier(auv_count=3, initial_course_rad=np.zeros(3), speed_mps=2.0)
    all_active = np.ones(3, dtype=bool)
    barrier.begin_step(0, deadline_s=10.0)
    answer(barrier, 0, [0, 1, 2])
    assert barrier.complete(all_active)
    barrier.integrated(all_active)
    assert barrier.unanswered_steps.tolist() == [0, 0, 0]

    barrier.begin_step(1, deadline_s=10.0)
    answer(barrier, 1, [0, 1])
    assert not barrier.complete(all_active)
    assert barrier.expire(11.0, all_active) == [2]
    assert barrier.complete(all_active)
    barrier.integrated(all_active)

    auv_1_stopped = np.array([True, False, True])   # an inactive AUV does not move: no count
    barrier.begin_step(2, deadline_s=20.0)
    answer(barrier, 2, [0])
    assert barrier.complete(auv_1_stopped)
    barrier.integrated(auv_1_stopped)

    barrier.begin_step(3, deadline_s=30.0)
    answer(barrier, 3, [0, 2])                  # AUV 2's planner is back
    assert not barrier.stale.any()
    barrier.integrated(auv_1_stopped)
    assert barrier.unanswered_steps.tolist() == [0, 0, 2]
