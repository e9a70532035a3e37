"""Lockstep bookkeeping: the simulator's barrier and pacing, and the steps a planner accepts."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from pdf_planner.core.scenario import Scenario


class Answer(NamedTuple):
    """Why a heading command was accepted or dropped by the barrier (a NamedTuple: one per
    command of every step)."""

    accepted: bool
    reason: str = ''
    rejoined: bool = False      # a stale planner is back, though this command came too late
    out_of_step: bool = False   # for a step other than the open one (a planner catching up)


ACCEPTED = Answer(True)
"""The answer to a command taken for the open step, the common case."""


class LockstepBarrier:
    """Collects one heading per AUV per step; missing planners past the deadline go stale.

    A stale planner's AUV keeps its last command and the barrier stops waiting for it; the
    planner is taken back as soon as it answers the open step or the one before it (it is in
    step again, only slower than the others that the barrier no longer waits for: from then on
    the barrier waits for it, within the deadline). With no stale planner
    the simulation is deterministic whatever the scheduling, since each step integrates only once
    every planner has answered that very step.
    """

    def __init__(self, *, auv_count: int, initial_course_rad: np.ndarray, speed_mps: float):
        if auv_count < 1:
            raise ValueError(f'auv_count: must be >= 1, got {auv_count}')
        self.auv_count = auv_count
        self.course_rad = np.array(initial_course_rad, dtype=float).reshape(auv_count)
        self.speed_mps = np.full(auv_count, float(speed_mps))
        self.stale = np.zeros(auv_count, dtype=bool)
        self.answered = np.zeros(auv_count, dtype=bool)
        self.unanswered_steps = np.zeros(auv_count, dtype=np.int64)
        """Steps integrated, per AUV, on its last command because its planner was stale: each
        makes the trajectories depend on the machine's timing, not on the scenario alone."""
        self._any_stale = False         # whether stale has any True (checked at every step)
        self.step = -1
        self.deadline_s = math.inf
        self._accepted = 0              # commands accepted for the open step
        self._live: int | None = None   # AUVs waited for at the open step (None: to count)
        self._waited = np.zeros(auv_count, dtype=bool)     # which, once counted

    def begin_step(self, step: int, *, deadline_s: float) -> None:
        """Open step `step`; answers must arrive before wall time deadline_s."""
        self.step = step
        self.deadline_s = deadline_s
        self.answered[:] = False
        self._accepted = 0
        self._live = None

    def set_deadline(self, step: int, deadline_s: float) -> bool:
        """Move the deadline of step to wall time deadline_s if it is the open step (True), e.g.
        a replan step's long wait cut short once the goal PDF its planners wait for is out."""
        if step != self.step:
            return False
        self.deadline_s = deadline_s
        return True

    def record(self, *, auv_id: int, step: int, course_rad: float, speed_mps: float) -> Answer:
        """Take a planner's command for the open step; refuse unknown ids, NaN, other steps.

        A malformed command is reported as such whatever step it names.
        """
        if not 0 <= auv_id < self.auv_count:
            return Answer(False, f'unknown auv_id {auv_id} (fleet has {self.auv_count})')
        if not (math.isfinite(course_rad) and math.isfinite(speed_mps)) or speed_mps < 0.0:
            return Answer(False, f'auv {auv_id}: invalid command ({course_rad}, {speed_mps})')
        if step == self.step - 1 and self.stale[auv_id]:
            self._back(auv_id)
            return Answer(False, f'auv {auv_id}: planner back after being stale (answered step '
                                 f'{step}, waited for from open step {self.step})', rejoined=True)
        if step != self.step:
            return Answer(False, f'auv {auv_id}: command for step {step}, open step is '
                                 f'{self.step}', out_of_step=True)
        if self.answered[auv_id]:
            return Answer(False, f'auv {auv_id}: step {step} answered twice')
        self.answered[auv_id] = True
        self._accepted += 1
        self.course_rad[auv_id] = course_rad
        self.speed_mps[auv_id] = speed_mps
        if self.stale[auv_id]:
            self._back(auv_id)
            return Answer(True, f'auv {auv_id}: planner back after being stale')
        return ACCEPTED

    def _back(self, auv_id: int) -> None:
        """A stale planner is live again."""
        self.stale[auv_id] = False
        self._live = None
        self._any_stale = bool(self.stale.any())

    def integrated(self, active: np.ndarray) -> None:
        """The open step was integrated: count it in unanswered_steps for every active AUV
        whose planner did not answer it (a stale one's)."""
        if self._any_stale:
            self.unanswered_steps += np.asarray(active, dtype=bool) & ~self.answered

    def complete(self, active: np.ndarray) -> bool:
        """True once every active AUV with a live planner has answered the open step (active
        is the same within a step).

        Checked by count first: with every AUV's command accepted (the common case) it is
        complete, and with fewer than planners waited for it cannot be; only in between are the
        arrays looked at.
        """
        if self._accepted == self.auv_count:
            return True
        if self._live is None:
            self._waited = np.asarray(active, dtype=bool) & ~self.stale
            self._live = int(np.count_nonzero(self._waited))
        if self._accepted < self._live:
            return False
        return not (self._waited > self.answered).any()      # one waited for, not answered

    def expire(self, now_s: float, active: np.ndarray) -> list[int]:
        """Mark planners that missed the deadline stale; return the ids newly marked."""
        if now_s < self.deadline_s:
            return []
        late = np.asarray(active, dtype=bool) & ~self.stale & ~self.answered
        self.stale |= late
        self._live = None
        self._any_stale = bool(self.stale.any())
        return [int(index) for index in np.flatnonzero(late)]


class StepPacer:
    """Holds the stepping to at most max_real_time_factor times real time (0: as fast as it goes).

    Step k is due one interval (step_s / factor of wall time) after step k-1 was due. A step that
    comes later than that (the planners were slower) may go out at once, but the schedule is
    kept at most one interval behind the wall clock: a stall is followed by one quick step, not
    by a burst that makes up for it.
    """

    def __init__(self, *, step_s: float, max_real_time_factor: float):
        if not (math.isfinite(max_real_time_factor) and max_real_time_factor >= 0.0):
            raise ValueError(f'max_real_time_factor: must be >= 0 (0: unlimited), got '
                             f'{max_real_time_factor}')
        if not (math.isfinite(step_s) and step_s > 0.0):
            raise ValueError(f'step_s: must be > 0, got {step_s}')
        self.interval_s = step_s / max_real_time_factor if max_real_time_factor > 0.0 else 0.0
        self.due_s = -math.inf

    def next_due(self, now_s: float) -> float:
        """The wall time at which the next step may be published (now_s or earlier: at once)."""
        self.due_s = max(self.due_s + self.interval_s, now_s - self.interval_s)
        return self.due_s


STAMP_TOLERANCE = 1e-3
"""How far (in steps) a fleet state's stamp may be from t_0 + step t_s: the simulator sums its
steps in floating point."""


@dataclass(frozen=True)
class StepTiming:
    """The steps of a mission, as a planner checks a fleet state's step and stamp against them."""

    start_s: float
    step_s: float
    step_count: int

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> StepTiming:
        """The scenario's t_0, t_s and number of steps."""
        return cls(start_s=scenario.time.start_s, step_s=scenario.time.step_s,
                   step_count=scenario.time.step_count)

    def refusal(self, step: int, time_s: float) -> str:
        """Why (step, time_s) cannot be a step of this mission ('' if it can): a step beyond
        the last, or a stamp other than t_0 + step t_s."""
        if not 0 <= step <= self.step_count:
            return f'step {step} is not a step of this mission (0 to {self.step_count})'
        expected_s = self.start_s + step * self.step_s
        if not abs(time_s - expected_s) <= STAMP_TOLERANCE * self.step_s:
            return f'step {step} stamped {time_s:g} s, not at its time {expected_s:g} s'
        return ''
