"""One AUV's planner: the eq.-22 heading from the eq.-21 potential, with local-minimum escape."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from pdf_planner.core.planning import potential
from pdf_planner.core.ocean.windows import CurrentCacheSettings, CurrentWindow
from pdf_planner.core.planning.fleet_view import split_fleet
from pdf_planner.core.planning.goals import GoalAssignment, GoalSettings
from pdf_planner.core.planning.local_minima import EscapeParams, LocalMinimumEscape
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.planning.potential import (PeerIndex, PlannerParams, PotentialField,
                                                 PotentialTerms)
from pdf_planner.core.scenario import Roi, Scenario


@dataclass(frozen=True)
class HeadingDecision:
    """The planner's answer at one step."""

    heading_rad: float             # commanded course, ENU (0 = +x, CCW positive)
    terms: PotentialTerms          # the eq.-21 terms at the AUV
    escaping: bool                 # the local-minimum escape bent the heading away from eq. 22


class AuvPlanner:
    """Eqs. 21-22 for AUV auv_id, with the state it keeps between steps (escape, last heading)."""

    def __init__(self, params: PlannerParams, escape: EscapeParams, roi: Roi, *, seed: int,
                 auv_id: int, current: CurrentCacheSettings | None = None,
                 goals: GoalAssignment | None = None) -> None:
        """A planner with no PDF snapshot and no obstacle yet; goals: the goal assignment of the
        `goals` attraction if shared with other planners (they compute the same goals)."""
        self.params = params
        self.current = current or CurrentCacheSettings()
        self.auv_id = auv_id
        self.field = PotentialField(params, roi)
        self.goals = None
        if params.attraction == 'goals':
            self.goals = goals or GoalAssignment(params.goals, roi)
        self._goal: np.ndarray | None = None      # the goal the field heads for
        self.escape = LocalMinimumEscape(escape, fov_radius_m=params.fov_radius_m,
                                         speed_mps=params.speed_mps, seed=seed, auv_id=auv_id)
        self.last_heading_rad = 0.0

    @classmethod
    def from_scenario(cls, scenario: Scenario, *, auv_id: int,
                      attraction_weight: float | None = None,
                      energy_weight: float | None = None,
                      goals: GoalAssignment | None = None) -> AuvPlanner:
        """Build from the `planner` and `fleet` sections; ScenarioError names a bad field."""
        params = PlannerParams.from_scenario(scenario, attraction_weight=attraction_weight,
                                             energy_weight=energy_weight)
        escape = scenario.settings.planner.escape
        return cls(params, escape, scenario.roi, seed=scenario.seed, auv_id=auv_id,
                   current=CurrentCacheSettings.from_scenario(scenario), goals=goals)

    def set_obstacles(self, polygons: Sequence[np.ndarray]) -> None:
        """Use these known obstacles (convex CCW polygons [m]) from now on."""
        self.field.set_obstacles(polygons)
        if self.goals is not None:
            self.goals.set_obstacles(polygons, grown_by_m=self.params.auv_radius_m)

    def step(self, position_m: np.ndarray, time_s: float, *, peers: PeerIndex,
             previous_peers: PeerIndex, current_mps: np.ndarray,
             steered_by_id: np.ndarray | None = None) -> HeadingDecision:
        """Heading for this step (eq. 22), updating the escape state.

        Args:
            position_m: (2,) own position x_j(t_k) [m].
            time_s: t_k [s].
            peers: the other AUVs at t_k.
            previous_peers: the other AUVs at t_(k-1).
            current_mps: (2,) current v(x_j, t_k) [m/s].
            steered_by_id: (fleet_count, 2) positions at t_k [m] of the AUVs being steered,
                this one included, NaN for the others: whom the goals attraction assigns
                goals to (None: keep the goals it has).
        """
        position_m = np.asarray(position_m, dtype=float)
        if (self.goals is not None and self.field.mixture is not None
                and steered_by_id is not None):
            self.goals.update(self.field.mixture, steered_by_id)
            goal = self.goals.goal_of(self.auv_id)
            if goal is not self._goal:
                self._goal = goal
                self.field.set_goal(goal)
        terms = self.field.evaluate(position_m, peers=peers, previous_peers=previous_peers,
                                    current_mps=current_mps)
        gradient = terms.gradient
        action = self.escape.update(
            position_m, time_s, attraction_gradient=terms.attraction_gradient,
            obstacle_gradient=terms.obstacle_gradient,
            repulsion_gradient=terms.repulsion_gradient, total_gradient=gradient,
            field=self.field)
        if action.heading_rad is not None:
            heading, escaping = action.heading_rad, True
        else:
            heading, escaping = terms.heading_rad, False
            if heading is None:
                heading = self.last_heading_rad
        self.last_heading_rad = heading
        return HeadingDecision(heading_rad=heading, terms=terms, escaping=escaping)


def compile_kernels() -> None:
    """Compile every numba kernel of a planner's step, or load them from numba's cache (next to
    the sources): scripts/setup.sh calls this, so that the planners of a first mission do not
    each compile them, and every planner process before its first step, so that no step of
    the lockstep waits for the loading."""
    potential.compile_kernels()
    roi = Roi(length_x_m=10000.0, length_y_m=10000.0)
    mixture = GaussianMixture(means=[[5000.0, 5000.0]], covariances=[np.eye(2) * 1e6],
                              weights=[1.0], roi=roi)
    GoalAssignment(GoalSettings(cell_m=2000.0, clearance_m=0.0), roi).pick(mixture, 2)
    payload = bytes(16)       # read-only arrays, as a node reads a fleet state's payload
    split_fleet(np.arange(2), np.frombuffer(payload), np.frombuffer(payload),
                np.frombuffer(payload, bool, 2), np.frombuffer(payload, bool, 2), own_id=0,
                fleet_count=2, previous_by_id=None)
    axis = np.array([0.0, 1.0])
    CurrentWindow(xs=axis, ys=axis, ts=axis, u=np.zeros((2, 2, 2)),
                  v=np.zeros((2, 2, 2))).at(np.zeros(2), 0.5)
