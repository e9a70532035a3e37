"""One AUV's planner: the eq.-22 heading from the eq.-21 potential, with local-minimum escape
and, on station, a loiter (core.loiter)."""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.ocean.windows import CurrentCacheSettings, CurrentWindow
from pdf_planner.core.planning import potential
from pdf_planner.core.planning.fleet_view import split_fleet
from pdf_planner.core.planning.goals import GoalAssignment, GoalSettings
from pdf_planner.core.planning.local_minima import EscapeParams, LocalMinimumEscape
from pdf_planner.core.planning.loiter import Loiter, LoiterParams
from pdf_planner.core.planning.potential import (Current, PeerIndex, PlannerParams, PotentialField,
                                                 PotentialTerms)
from pdf_planner.core.scenario import Roi, Scenario
from pdf_planner.core.vehicle.dynamics import wrap_angle


class HeadingDecision(NamedTuple):
    """The planner's answer at one step (a named tuple: built at every step)."""

    heading_rad: float             # commanded course, ENU (0 = +x, CCW positive)
    terms: PotentialTerms          # the eq.-21 terms at the AUV
    escaping: bool                 # the local-minimum escape bent the heading away from eq. 22
    loitering: bool = False        # the AUV loiters around its station point (core.loiter)


class AuvPlanner:
    """Eqs. 21-22 for AUV auv_id, with the state it keeps between steps (escape, loiter, last
    heading)."""

    def __init__(self, params: PlannerParams, escape: EscapeParams, roi: Roi, *, seed: int,
                 auv_id: int, current: CurrentCacheSettings | None = None,
                 goals: GoalAssignment | None = None, loiter: LoiterParams | None = None,
                 max_course_change_rad: float | None = None) -> None:
        """A planner with no PDF snapshot and no obstacle yet; goals: the goal assignment of the
        `goals` attraction if shared with other planners (they compute the same goals); loiter:
        how it keeps station (default LoiterParams()); max_course_change_rad: the most its
        commanded course changes from one step to the next outside escapes (None: no limit)."""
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
        self.loiter = Loiter(loiter or LoiterParams())
        self.max_course_change_rad = max_course_change_rad
        self.last_heading_rad = 0.0
        self._previous_descent: tuple[np.ndarray, float | None] = (np.zeros(2), None)
        self._decided = False                     # a heading has been commanded

    @classmethod
    def from_scenario(cls, scenario: Scenario, *, auv_id: int,
                      attraction_weight: float | None = None,
                      energy_weight: float | None = None,
                      goals: GoalAssignment | None = None) -> AuvPlanner:
        """Build from the `planner` and `fleet` sections; ScenarioError names a bad field."""
        params = PlannerParams.from_scenario(scenario, attraction_weight=attraction_weight,
                                             energy_weight=energy_weight)
        planner = scenario.settings.planner
        change = planner.max_course_change_deg
        return cls(params, planner.escape, scenario.roi, seed=scenario.seed, auv_id=auv_id,
                   current=CurrentCacheSettings.from_scenario(scenario), goals=goals,
                   loiter=planner.loiter,
                   max_course_change_rad=None if change is None else math.radians(change))

    def set_obstacles(self, polygons: Sequence[np.ndarray]) -> None:
        """Use these known obstacles (convex CCW polygons [m]) from now on."""
        self.field.set_obstacles(polygons)
        if self.goals is not None:
            self.goals.set_obstacles(polygons, grown_by_m=self.params.auv_radius_m)

    def step(self, position_m: np.ndarray, time_s: float, *, peers: PeerIndex,
             previous_peers: PeerIndex, current_mps: Current,
             steered_by_id: np.ndarray | None = None) -> HeadingDecision:
        """Heading for this step (eq. 22), updating the escape state.

        Args:
            position_m: (2,) own position x_j(t_k) [m].
            time_s: t_k [s].
            peers: the other AUVs at t_k.
            previous_peers: the other AUVs at t_(k-1).
            current_mps: current v(x_j, t_k) (u, v) [m/s], a (2,) array or a pair.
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
        loitering = False
        if action.heading_rad is not None:
            self.loiter.stop()
            heading, escaping = action.heading_rad, True
        else:
            heading, escaping = terms.heading_rad, False
            loiter = self._loiter(position_m, time_s, heading, peers=peers,
                                  previous_peers=previous_peers, current_mps=current_mps)
            if loiter is not None:
                heading, loitering = loiter, True
            elif heading is None:
                heading = self.last_heading_rad
            if self.max_course_change_rad is not None and self._decided:
                change = float(wrap_angle(heading - self.last_heading_rad))
                if abs(change) > self.max_course_change_rad:
                    heading = float(wrap_angle(self.last_heading_rad + math.copysign(
                        self.max_course_change_rad, change)))
        self._decided = True
        self.last_heading_rad = heading
        self._previous_descent = (position_m, terms.heading_rad)
        return HeadingDecision(heading, terms, escaping, loitering)

    def _loiter(self, position_m: np.ndarray, time_s: float, descent_rad: float | None, *,
                peers: PeerIndex, previous_peers: PeerIndex,
                current_mps: Current) -> float | None:
        """The loiter course when the AUV holds station, None when it follows eq. 22 (whose
        heading now is descent_rad): core.loiter. It starts to hold station when, on station,
        eq. 22 turns by more than 90 deg from one step to the next (the AUV has just passed
        the equilibrium, between its last position and this one) or the local-minimum detector
        finds it making no progress (core.local_minima.LocalMinimumEscape.holding)."""
        loiter = self.loiter
        if not loiter.params.enabled:
            return None
        tolerance = self.escape.params.station_tolerance
        if loiter.active and not self.field.on_station(loiter.centre_m, tolerance):
            loiter.stop()
        if not loiter.active:
            previous_m, previous_rad = self._previous_descent
            centre = None
            if (previous_rad is not None and descent_rad is not None
                    and abs(wrap_angle(descent_rad - previous_rad)) > 0.5 * math.pi
                    and self.field.on_station(position_m, tolerance)):
                centre = 0.5 * (np.asarray(previous_m) + position_m)
            else:
                centre = self.escape.holding(self.field)
            if centre is None:
                return None
            loiter.start(centre, position_m, self.last_heading_rad, time_s)
        gradient = self.field.evaluate(loiter.centre_m, peers=peers,
                                       previous_peers=previous_peers,
                                       current_mps=current_mps).gradient
        return loiter.heading(position_m, time_s, gradient)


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
