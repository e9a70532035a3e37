"""How NLP 10-12 is solved: the `optimizer` section with what it needs of the fleet, and
the replan times of the receding horizon."""
from __future__ import annotations

from dataclasses import dataclass

from pdf_planner.core.detection.reachability import FleetStart
from pdf_planner.core.scenario import Scenario, ScenarioError, TimeSpan
from pdf_planner.core.scenario.settings import OptimizerSection


NLP_DEFAULTS = OptimizerSection()
"""The `optimizer` section's defaults (core.settings)."""


@dataclass(frozen=True)
class OptimizerSettings:
    """How NLP 10-12 is solved: the `optimizer` section with the fleet's start where
    reachability or the mission objective needs it."""

    random_starts: int = NLP_DEFAULTS.random_starts
    max_weight_change_per_step: float | None = NLP_DEFAULTS.max_weight_change_per_step
    tolerance: float = NLP_DEFAULTS.tolerance
    max_iterations: int = NLP_DEFAULTS.max_iterations
    joint_coupling: bool = NLP_DEFAULTS.joint_coupling
    enabled: bool = NLP_DEFAULTS.enabled
    reachable_from: FleetStart | None = None      # reachability: the fleet's start and speed
    replan_period_s: float | None = NLP_DEFAULTS.replan_period_s
    mission_from: FleetStart | None = None        # objective mission: the fleet's start, speed

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> OptimizerSettings:
        """The scenario's `optimizer` section, checked across sections.

        optimizer.replan_period_s needs optimizer.reachability or objective mission, and
        optimizer.enabled (the paper's NLP does not depend on where the fleet is, and disabled
        weights are not solved), and a multiple of time.step_s (a replan starts from a fleet
        state).

        Raises:
            ScenarioError: naming the offending field.
        """
        section = scenario.settings.optimizer
        settings = cls(
            random_starts=section.random_starts,
            max_weight_change_per_step=section.max_weight_change_per_step,
            tolerance=section.tolerance, max_iterations=section.max_iterations,
            joint_coupling=section.joint_coupling, enabled=section.enabled,
            reachable_from=(FleetStart.from_scenario(scenario) if section.reachability
                            else None),
            replan_period_s=_replan_period(section.replan_period_s, scenario.time),
            mission_from=(FleetStart.from_scenario(scenario, needed_by='optimizer.objective')
                          if section.objective == 'mission' else None))
        if (settings.replan_period_s is not None and settings.reachable_from is None
                and settings.mission_from is None):
            raise ScenarioError('optimizer.replan_period_s: needs optimizer.reachability: true '
                                'or optimizer.objective: mission (the paper\'s NLP does not '
                                'depend on where the fleet is)')
        if settings.replan_period_s is not None and not settings.enabled:
            raise ScenarioError('optimizer.replan_period_s: needs optimizer.enabled: true')
        return settings

    @property
    def fleet_start(self) -> FleetStart | None:
        """The fleet's deployment and speed, if reachability or the mission objective uses it."""
        return self.reachable_from or self.mission_from


MULTIPLE_TOLERANCE = 1e-9
"""A time counts as a multiple of a period when their ratio is this close (relative, at least
absolute) to an integer."""


def is_multiple(time_s: float, period_s: float) -> bool:
    """Whether time_s is a whole number of period_s, within MULTIPLE_TOLERANCE."""
    ratio = time_s / period_s
    return abs(ratio - round(ratio)) <= MULTIPLE_TOLERANCE * max(1.0, abs(ratio))


def _replan_period(value: float | None, span: TimeSpan) -> float | None:
    """`optimizer.replan_period_s`: None, or a period that is a multiple of time.step_s."""
    if value is None:
        return None
    period_s = value
    if not is_multiple(period_s, span.step_s) or round(period_s / span.step_s) < 1:
        raise ScenarioError(f'optimizer.replan_period_s: {period_s:g} s is not a multiple of '
                            f'time.step_s ({span.step_s:g} s)')
    return period_s


def replan_times(span: TimeSpan, period_s: float | None) -> dict[int, float]:
    """The receding-horizon replans as {step: time_s}: t_0 + j period for j >= 1,
    strictly before t_f (none without a period); the optimizer re-solves from the fleet state
    of each step, and the simulator gives the planners time to wait for it.
    """
    if period_s is None:
        return {}
    stride = int(round(period_s / span.step_s))
    return {step: span.start_s + step * span.step_s
            for step in range(stride, span.step_count, stride)}
