"""A goal PDF the fleet can reach: transport constraints on the mixing mass of eq. 9.

The mixing mass w_ik of component i sits at its mean mu_i(t_k). Taking the mixture at t_k to the
one at t_k+1 costs the optimal-transport cost sum_il pi_il |mu_i(t_k) - mu_l(t_k+1)| of the best
plan pi >= 0 with marginals w_k and w_k+1: the Wasserstein-1 distance between the mixtures of
point masses at the means (for components that only translate, an upper bound on W1 between the
mixtures themselves). n AUVs moving at V carry their mass of 1/n each at most V (t_k+1 - t_k),
so the reachable NLP (10-12 with these constraints) asks the cost to be at most that: from the
fleet's start (n point masses of 1/n, the deployment at t_0) to t_1, and from each t_k to t_k+1.
The plans are variables of one linear program with the weights, so the constraints are linear
and exact, and every schedule ReachableSet returns satisfies them.

The mission objective (optimizer.objective: mission) prices the deployment leg instead of
bounding it: mission_probability is the time-integrated P_t of the fleet predicted to move from
its start toward each snapshot at V, not of f* itself, and best_for_mission keeps the candidate
schedule (the NLP's solution, each component held alone) the fleet detects most with.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

from pdf_planner.core.detection.coverage import CoverageModel
from pdf_planner.core.vehicle.deployment import Deployment
from pdf_planner.core.density.mixture import GaussianMixture, MixtureSchedule
from pdf_planner.core.scenario import Scenario, ScenarioError

LP_OPTIONS = {'primal_feasibility_tolerance': 1e-10, 'dual_feasibility_tolerance': 1e-10,
              'presolve': False}
"""HiGHS tolerances: a returned schedule misses a transport budget by about 1e-10 km at most.
With them HiGHS's presolve calls feasible plans between marginals with masses of 1e-11 (the
paper's NLP leaves such) infeasible, and the LPs are small enough to go without it."""

EXCESS_MARGIN_KM = 1e-9
"""A leg's least excess is widened by this (1 um), so that the later LPs, which must meet it to
the solver's tolerance, are never refused as infeasible."""


@dataclass(frozen=True, eq=False)
class FleetStart:
    """Where the fleet is at time_s and how fast it moves: the origin of the reachable NLP."""

    positions_m: np.ndarray   # (n, 2) [m], each a point mass of 1/n
    time_s: float             # when the fleet is there (t_0 for the deployment) [s]
    speed_mps: float          # V, the AUVs' speed over ground [m/s]

    @classmethod
    def from_scenario(cls, scenario: Scenario, *,
                      needed_by: str = 'optimizer.reachability') -> FleetStart:
        """The deployment at t_0 (fleet.initial_positions: listed or grid) and fleet.speed_mps.

        Raises:
            ScenarioError: naming the field; a sampled deployment (drawn from f* itself) is
                refused as the needed_by field's.
        """
        deployment = Deployment.from_scenario(scenario)
        if deployment.needs_goal_pdf:
            raise ScenarioError(f'{needed_by}: needs a deployment that does not depend '
                                'on f* (fleet.initial_positions: listed or grid, not sampled)')
        return cls(positions_m=deployment.positions(), time_s=scenario.time.start_s,
                   speed_mps=scenario.settings.fleet.speed_mps)


def distance_matrix_km(sources_m: np.ndarray, targets_m: np.ndarray) -> np.ndarray:
    """|x_a - y_b| [km] between sources (A, 2) and targets (B, 2) [m], as (A, B)."""
    offsets = sources_m[:, np.newaxis, :] - targets_m[np.newaxis, :, :]
    return np.linalg.norm(offsets, axis=-1) / 1000.0


def transport_plan(source_masses: np.ndarray, target_masses: np.ndarray,
                   costs_km: np.ndarray) -> tuple[np.ndarray, float]:
    """The optimal-transport plan pi >= 0 (A, B) with the two marginals that minimizes <C, pi>,
    and that cost (an LP)."""
    sources, targets = costs_km.shape
    marginals = sparse.vstack([sparse.kron(sparse.eye(sources), np.ones((1, targets))),
                               sparse.kron(np.ones((1, sources)), sparse.eye(targets))])
    solution = linprog(costs_km.ravel(), A_eq=marginals,
                       b_eq=np.concatenate([source_masses, target_masses]), bounds=(0.0, None),
                       method='highs', options=LP_OPTIONS)
    if solution.status != 0:
        raise ValueError(f'transport LP failed: {solution.message}')
    return np.maximum(solution.x.reshape(sources, targets), 0.0), float(solution.fun)


def transport_cost_km(source_masses: np.ndarray, target_masses: np.ndarray,
                      costs_km: np.ndarray) -> float:
    """Optimal-transport cost min <C, pi> over plans pi >= 0 with the two marginals (an LP)."""
    return transport_plan(source_masses, target_masses, costs_km)[1]


PLAN_SHARE_MIN = 1e-9
"""Shares of an AUV's mass below this are left out of the predicted fleet (LP round-off)."""


def predicted_fleet(schedule: MixtureSchedule, weights: np.ndarray, time_s: float,
                    start: FleetStart) -> GaussianMixture:
    """Where the fleet is at time_s if it heads for f*(time_s) (weights (m,)) from its start.

    Each AUV's 1/n splits over the components as the optimal-transport plan from the start to
    the mixing mass at the means sends it (the plan of the deployment leg); each share moves
    straight from its AUV's start toward its component's mean at V and stops there, and is
    spread as that component. Once every share has arrived the prediction is f*(time_s).
    Optimistic: the AUVs are taken to have aimed at this snapshot from the start.
    """
    means, covariances = schedule.components_at(time_s)
    count = len(start.positions_m)
    plan, _ = transport_plan(np.full(count, 1.0 / count), weights,
                             distance_matrix_km(start.positions_m, means))
    auvs, components = np.nonzero(plan > PLAN_SHARE_MIN)
    offsets = means[components] - start.positions_m[auvs]
    distances = np.linalg.norm(offsets, axis=1)
    travelled = start.speed_mps * max(time_s - start.time_s, 0.0)
    progress = np.minimum(1.0, travelled / np.maximum(distances, np.finfo(float).tiny))
    shares = plan[auvs, components]
    return GaussianMixture(means=start.positions_m[auvs] + progress[:, np.newaxis] * offsets,
                           covariances=covariances[components], weights=shares / shares.sum(),
                           roi=schedule.roi)


def mission_probability(coverage: CoverageModel, schedule: MixtureSchedule, weights: np.ndarray,
                        start: FleetStart) -> float:
    """Time-integrated P_t (eq. 10's rectangle rule) of the fleet as predicted_fleet moves it
    toward the schedule's snapshots (weights (M, m)), not of f* itself: P_t (eqs. 7-8) with the
    predicted density as f_x at each t_k. What a fleet deployed at start detects over the
    mission, transit included, if it follows f*; eq. 10 credits f*(t_k) whether or not the
    fleet can be there.
    """
    values = []
    for time_s, row in zip(schedule.times_s, weights):
        fleet = predicted_fleet(schedule, row, float(time_s), start)
        density = np.einsum('i,ijk->jk', fleet.weights, coverage.density_grids(fleet))
        values.append(coverage.probability(coverage.correlate(density[np.newaxis]), np.ones(1)))
    return float(np.mean(values))


class ReachableSet:
    """The (M, m) schedules of weights that meet the transport constraints, as an LP's feasible
    set over the weights W, the plans P_0 (n, m) from the fleet's start to t_1 and P_k (m, m)
    from t_k to t_k+1 (marginals: 1/n per AUV, w_1; w_k, w_k+1), and the cost of each plan
    within its budget.

    The budget of a leg is V times its duration, plus the least excess any schedule needs where
    none meets that (the default mission's deployment line lies about 7 km from the nearest
    component means on average, and V (t_1 - t_0) is 3.6 km): found once by a first LP that
    minimizes the total excess, so the NLP asks the mixture to be as reachable as it can be.
    With max_weight_change (the coupling of NLP 10-12) |w_ik - w_i,k-1| is bounded too.
    The cost bounds the fleet's mean displacement, not each AUV's: a schedule may move a few
    AUVs' share of the mass farther than V Delta t while the others stay (a necessary condition
    for the fleet to follow it, not a sufficient one).
    """

    def __init__(self, schedule: MixtureSchedule, start: FleetStart, *,
                 max_weight_change: float | None = None) -> None:
        """Build the LP and find the budgets.

        Raises:
            ValueError: if the fleet's start is not before t_1.
        """
        times = schedule.times_s
        if not start.time_s < times[0]:
            raise ValueError(f'start.time_s: {start.time_s:g} s is not before t_1 = '
                             f'{times[0]:g} s')
        steps, count = schedule.weights.shape
        means = [schedule.components_at(float(time_s))[0] for time_s in times]
        self.leg_costs_km = [distance_matrix_km(start.positions_m, means[0])] + [
            distance_matrix_km(means[k], means[k + 1]) for k in range(steps - 1)]
        durations_s = np.diff(np.concatenate([[start.time_s], times]))
        self.allowances_km = start.speed_mps * durations_s / 1000.0
        self.shape = (steps, count)
        self.fleet_size = len(start.positions_m)
        plan_sizes = [cost.size for cost in self.leg_costs_km]
        self._plan_offsets = steps * count + np.concatenate([[0], np.cumsum(plan_sizes)])
        self.variable_count = int(self._plan_offsets[-1]) + steps      # + one excess per leg
        self._equalities, self._equality_rhs = self._marginal_rows()
        self._inequalities, self._coupling_rhs = self._budget_and_coupling_rows(
            max_weight_change)
        total_excess = np.concatenate([np.zeros(self._plan_offsets[-1]), np.ones(steps)])
        excess = self._solve(total_excess, lower=np.zeros(self.shape), upper=np.ones(self.shape),
                             budgets_km=self.allowances_km, excess_allowed=True)[1]
        self.excess_km = np.where(excess > 0.0, excess + EXCESS_MARGIN_KM, 0.0)
        self.budgets_km = self.allowances_km + self.excess_km

    def _weight_index(self, step: int, component: int) -> int:
        """Column of w_ik (step k, component i) in the LP."""
        return step * self.shape[1] + component

    def _marginal_rows(self) -> tuple[sparse.csr_array, np.ndarray]:
        """Rows of the plans' marginals: P_0 1 = 1/n, 1' P_0 = w_1, P_k 1 = w_k, 1' P_k = w_k+1
        (sum_i w_ik = 1 follows)."""
        rows, columns, values, rhs = [], [], [], []

        def add_row(entries: list[tuple[int, float]], value: float) -> None:
            for column, coefficient in entries:
                rows.append(len(rhs))
                columns.append(column)
                values.append(coefficient)
            rhs.append(value)

        for leg, costs in enumerate(self.leg_costs_km):
            sources, targets = costs.shape
            offset = int(self._plan_offsets[leg])
            for source in range(sources):
                entries = [(offset + source * targets + target, 1.0) for target in range(targets)]
                if leg == 0:
                    add_row(entries, 1.0 / self.fleet_size)
                else:
                    add_row(entries + [(self._weight_index(leg - 1, source), -1.0)], 0.0)
            for target in range(targets):
                entries = [(offset + source * targets + target, 1.0) for source in range(sources)]
                add_row(entries + [(self._weight_index(leg, target), -1.0)], 0.0)
        matrix = sparse.csr_array((values, (rows, columns)),
                                  shape=(len(rhs), self.variable_count))
        return matrix, np.array(rhs)

    def _budget_and_coupling_rows(self, max_weight_change: float | None
                                  ) -> tuple[sparse.csr_array, np.ndarray]:
        """Rows <C_k, P_k> - excess_k <= budget_k (one per leg), then +-(w_k - w_k-1) <= delta."""
        steps, count = self.shape
        blocks = []
        for leg, costs in enumerate(self.leg_costs_km):
            row = sparse.lil_array((1, self.variable_count))
            start = int(self._plan_offsets[leg])
            row[0, start:start + costs.size] = costs.ravel()
            row[0, int(self._plan_offsets[-1]) + leg] = -1.0
            blocks.append(row)
        coupling_rhs = np.zeros(0)
        if max_weight_change is not None and steps > 1:
            differences = sparse.kron(
                sparse.eye(steps - 1, steps, 1) - sparse.eye(steps - 1, steps), sparse.eye(count))
            padding = sparse.csr_array((differences.shape[0],
                                        self.variable_count - steps * count))
            blocks += [sparse.hstack([differences, padding]),
                       sparse.hstack([-differences, padding])]
            coupling_rhs = np.full(2 * differences.shape[0], max_weight_change)
        return sparse.vstack(blocks).tocsr(), coupling_rhs

    def _solve(self, objective: np.ndarray, *, lower: np.ndarray, upper: np.ndarray,
               budgets_km: np.ndarray, excess_allowed: bool) -> tuple[np.ndarray, np.ndarray]:
        """Minimize objective . z over the LP's variables z with lower <= W <= upper, the excess
        0 unless allowed; returns W (M, m) and the excess per leg."""
        steps, count = self.shape
        weights_size = steps * count
        bounds = np.zeros((self.variable_count, 2))
        bounds[:weights_size, 0], bounds[:weights_size, 1] = lower.ravel(), upper.ravel()
        bounds[weights_size:, 1] = np.inf
        if not excess_allowed:
            bounds[-steps:, 1] = 0.0
        solution = linprog(objective, A_ub=self._inequalities,
                           b_ub=np.concatenate([budgets_km, self._coupling_rhs]),
                           A_eq=self._equalities, b_eq=self._equality_rhs, bounds=bounds,
                           method='highs', options=LP_OPTIONS)
        if solution.status != 0:
            raise ValueError(f'reachability LP failed: {solution.message}')
        weights = np.clip(solution.x[:weights_size].reshape(self.shape), lower, upper)
        return weights, solution.x[-steps:]

    def maximize(self, gains: np.ndarray, *, lower: np.ndarray | None = None,
                 upper: np.ndarray | None = None) -> np.ndarray:
        """The reachable schedule (M, m) that maximizes sum_ik gains_ik w_ik, within the budgets
        and lower <= w_ik <= upper (default 0 and 1); lower and upper must admit one."""
        lower = np.zeros(self.shape) if lower is None else lower
        upper = np.ones(self.shape) if upper is None else upper
        objective = np.concatenate([-np.asarray(gains, dtype=float).ravel(),
                                    np.zeros(self.variable_count - gains.size)])
        return self._solve(objective, lower=lower, upper=upper, budgets_km=self.budgets_km,
                           excess_allowed=False)[0]

    def transport_costs_km(self, weights: np.ndarray) -> np.ndarray:
        """The optimal-transport cost of each leg of a schedule (M, m), each by its own LP."""
        sources = [np.full(self.fleet_size, 1.0 / self.fleet_size)] + list(weights[:-1])
        return np.array([transport_cost_km(source, target, costs)
                         for source, target, costs in zip(sources, weights, self.leg_costs_km)])


def component_holds(schedule: MixtureSchedule, speed_mps: float) -> list[np.ndarray]:
    """The schedules (M, m) that keep all the mixing mass on one component, one per component
    whose mean moves at most V (t_k+1 - t_k) between consecutive collocation times (a hold's
    transport cost between snapshots): candidates of the mission objective, where P_t rewards
    packing the sensors on one component."""
    means = np.array([schedule.components_at(float(time_s))[0] for time_s in schedule.times_s])
    steps_km = np.linalg.norm(np.diff(means, axis=0), axis=-1) / 1000.0      # (M - 1, m)
    allowances_km = speed_mps * np.diff(schedule.times_s)[:, np.newaxis] / 1000.0
    movable = np.all(steps_km <= allowances_km, axis=0)
    return [np.tile(unit, (schedule.collocation_count, 1))
            for unit in np.eye(schedule.component_count)[movable]]


def best_for_mission(coverage: CoverageModel, schedule: MixtureSchedule,
                     candidates: list[np.ndarray], start: FleetStart, *,
                     margin: float = 0.0) -> tuple[np.ndarray, list[float]]:
    """The candidate schedule (M, m) the fleet, leaving start, detects most with over the
    mission (mission_probability), and every candidate's value; the first of equals wins, and
    the first candidate (the plan in force) unless another beats it by more than the relative
    margin."""
    values = [mission_probability(coverage, schedule, weights, start) for weights in candidates]
    best = int(np.argmax(values))
    if values[best] <= values[0] * (1.0 + margin):
        best = 0
    return candidates[best], values
