"""Mixing-proportion optimizer of NLP 10-12: maximize P_t over the weights w_ik by SLSQP."""
from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import minimize

from pdf_planner.core.coverage import CoverageModel
from pdf_planner.core.mixture import MixtureSchedule
from pdf_planner.core.reachability import (FleetStart, ReachableSet, best_for_mission,
                                           component_holds)
from pdf_planner.core.scenario import (Scenario, ScenarioError, TimeSpan, as_float, as_int,
                                       require)


@dataclass(frozen=True)
class OptimizerSettings:
    """Options of the multi-start SLSQP solve (scenario section `optimizer`)."""

    random_starts: int = 4                        # random vertices and interior points per t_k
    max_weight_change_per_step: float | None = None  # coupling: max |w_ik - w_i,k-1|, or None
    tolerance: float = 1e-10                      # SLSQP ftol on P_t / P_t(uniform); SLP stop
    max_iterations: int = 100                     # SLSQP (reachability: SLP) steps per start
    joint_coupling: bool = True                   # with coupling, polish all t_k together
    enabled: bool = True                          # False: keep the scenario's weights
    reachable_from: FleetStart | None = None      # reachability: the fleet's start and speed
    replan_period_s: float | None = None          # reachability: re-solve this often, or None
    mission_from: FleetStart | None = None        # objective mission: the fleet's start, speed

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> OptimizerSettings:
        """Validate the scenario's `optimizer` section.

        optimizer.replan_period_s (issue 18) needs optimizer.reachability or objective mission,
        and optimizer.enabled (the paper's NLP does not depend on where the fleet is, and
        disabled weights are not solved), and a multiple of time.step_s (a replan starts from a
        fleet state).

        Raises:
            ScenarioError: naming the offending field.
        """
        section = scenario.section('optimizer')
        change = require(section, 'max_weight_change_per_step', 'optimizer')
        settings = cls(
            random_starts=as_int(require(section, 'random_starts', 'optimizer'),
                                 'optimizer.random_starts', minimum=0),
            max_weight_change_per_step=None if change is None else as_float(
                change, 'optimizer.max_weight_change_per_step', strictly_positive=True,
                maximum=1.0),
            tolerance=as_float(section.get('tolerance', cls.tolerance), 'optimizer.tolerance',
                               strictly_positive=True),
            max_iterations=as_int(section.get('max_iterations', cls.max_iterations),
                                  'optimizer.max_iterations', minimum=1),
            joint_coupling=_as_bool(section.get('joint_coupling', cls.joint_coupling),
                                    'optimizer.joint_coupling'),
            enabled=_as_bool(section.get('enabled', cls.enabled), 'optimizer.enabled'),
            reachable_from=(FleetStart.from_scenario(scenario) if _as_bool(
                section.get('reachability', False), 'optimizer.reachability') else None),
            replan_period_s=_replan_period(section.get('replan_period_s'), scenario.time),
            mission_from=(FleetStart.from_scenario(scenario, needed_by='optimizer.objective')
                          if _objective(section.get('objective', 'paper')) == 'mission'
                          else None))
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


OBJECTIVES = ('paper', 'mission')
"""optimizer.objective: eq. 10 (P_t of f*), or the mission's (P_t of the fleet moving to f*)."""


def _objective(value: object) -> str:
    """`optimizer.objective`, one of OBJECTIVES, or ScenarioError."""
    if value not in OBJECTIVES:
        raise ScenarioError(f'optimizer.objective: expected one of {OBJECTIVES}, got {value!r}')
    return str(value)


def _replan_period(value: object, span: TimeSpan) -> float | None:
    """`optimizer.replan_period_s`: None, or a period > 0 that is a multiple of time.step_s."""
    if value is None:
        return None
    period_s = as_float(value, 'optimizer.replan_period_s', strictly_positive=True)
    if not is_multiple(period_s, span.step_s) or round(period_s / span.step_s) < 1:
        raise ScenarioError(f'optimizer.replan_period_s: {period_s:g} s is not a multiple of '
                            f'time.step_s ({span.step_s:g} s)')
    return period_s


def replan_times(span: TimeSpan, period_s: float | None) -> dict[int, float]:
    """The receding-horizon replans (issue 18) as {step: time_s}: t_0 + j period for j >= 1,
    strictly before t_f (none without a period); the optimizer re-solves from the fleet state
    of each step, and the simulator gives the planners time to wait for it.
    """
    if period_s is None:
        return {}
    stride = int(round(period_s / span.step_s))
    return {step: span.start_s + step * span.step_s
            for step in range(stride, span.step_count, stride)}


def _as_bool(value: object, field: str) -> bool:
    """A YAML boolean, or ScenarioError naming field."""
    if not isinstance(value, bool):
        raise ScenarioError(f'{field}: expected true or false, got {value!r}')
    return value


@dataclass(frozen=True)
class OptimizationResult:
    """Optimized weights at the collocation times and P_t per t_k against uniform weights."""

    schedule: MixtureSchedule          # the input schedule with the optimized weights
    optimized_probability: np.ndarray  # (M,) P_t(t_k) with the optimized weights
    uniform_probability: np.ndarray    # (M,) P_t(t_k) with w_ik = 1/m
    evaluations: int                   # objective-and-gradient evaluations, all starts
    elapsed_s: float                   # wall time [s]

    @property
    def time_integrated_probability(self) -> float:
        """Objective of NLP 10: P_t integrated over [t_0, t_f] / (t_f - t_0) (rectangle rule)."""
        return float(np.mean(self.optimized_probability))

    @property
    def uniform_time_integrated_probability(self) -> float:
        """The same with uniform weights."""
        return float(np.mean(self.uniform_probability))


CACHE_FORMAT = 1
"""Version of the cached results; raise it when a change of this module changes them."""

CACHE_SECTIONS = ('roi', 'time', 'fleet', 'track_detection', 'mixture', 'optimizer')
"""The scenario sections a result depends on (with the seed), hashed into its cache key."""

UNCACHED_FIELDS = {'optimizer': ('replan_period_s',), 'fleet': ('sampling_draw',)}
"""Fields the cached (initial) solution does not depend on, by section: left out of its key, so
a mission that replans shares the solution of one that does not, and so do the draws of a
sampled deployment (which the options that take the fleet's start refuse)."""


def cache_key(scenario: Scenario) -> str:
    """Hash of everything optimize_schedule's result depends on (16 hex digits).

    With optimizer.reachability or objective mission the fleet's start positions enter too: the
    grid deployment follows from the obstacles and planner.auv_radius_m, sections that are not
    hashed.
    """
    key = {'format': CACHE_FORMAT, 'seed': scenario.seed,
           **{name: scenario.section(name) for name in CACHE_SECTIONS}}
    for section, names in UNCACHED_FIELDS.items():
        key[section] = {field: value for field, value in key[section].items()
                        if field not in names}
    settings = OptimizerSettings.from_scenario(scenario)
    for name in ('reachable_from', 'mission_from'):
        start = getattr(settings, name)
        if start is not None:
            key[name] = [start.positions_m.tolist(), start.time_s, start.speed_mps]
    text = json.dumps(key, sort_keys=True, default=str)
    return hashlib.sha256(text.encode('utf-8')).hexdigest()[:16]


def save_result(result: OptimizationResult, path: Path) -> None:
    """Write the optimized weights and P_t values to an .npz file (schedule not included)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open('wb') as stream:
        np.savez(stream, weights=result.schedule.weights,
                 optimized_probability=result.optimized_probability,
                 uniform_probability=result.uniform_probability,
                 evaluations=np.array(result.evaluations), elapsed_s=np.array(result.elapsed_s))


def load_result(path: Path, schedule: MixtureSchedule) -> OptimizationResult:
    """The result save_result wrote for schedule; ValueError if the file is not one for it."""
    try:
        with np.load(path, allow_pickle=False) as data:
            weights = data['weights']
            optimized, uniform = data['optimized_probability'], data['uniform_probability']
            evaluations, elapsed_s = int(data['evaluations']), float(data['elapsed_s'])
    except (OSError, KeyError, ValueError) as error:
        raise ValueError(f'{path}: not an optimization result ({error})') from None
    count = schedule.collocation_count
    if (weights.shape != schedule.weights.shape or optimized.shape != (count,)
            or uniform.shape != (count,)):
        raise ValueError(f'{path}: shaped for another schedule ({weights.shape} weights)')
    return OptimizationResult(schedule=schedule.with_weights(weights),
                              optimized_probability=optimized, uniform_probability=uniform,
                              evaluations=evaluations, elapsed_s=elapsed_s)


FEASIBILITY_TOLERANCE = 1e-9
"""How far a point may miss sum w = 1 or its bounds and still count as feasible."""

ProgressCallback = Callable[[int, int, float, float], None]
"""progress(k, M, optimized P_t(t_k), uniform P_t(t_k)), called after each collocation time."""


def project_to_bounds_simplex(point: np.ndarray, lower: np.ndarray,
                              upper: np.ndarray) -> np.ndarray:
    """Euclidean projection onto {lower <= w <= upper, sum w = 1} (which must be non-empty)."""
    if np.all(point >= lower) and np.all(point <= upper) and np.sum(point) == 1.0:
        return point.copy()
    low, high = float(np.min(point - upper)), float(np.max(point - lower))
    for _ in range(100):
        shift = 0.5 * (low + high)
        if np.clip(point - shift, lower, upper).sum() > 1.0:
            low = shift
        else:
            high = shift
    projected = np.clip(point - 0.5 * (low + high), lower, upper)
    return projected / projected.sum()


def starting_points(count: int, *, previous: np.ndarray | None, random_starts: int,
                    rng: np.random.Generator) -> list[np.ndarray]:
    """Starts for one t_k: uniform, the previous t_k's optimum, random vertices and interiors."""
    starts = [np.full(count, 1.0 / count)]
    if previous is not None:
        starts.append(previous.copy())
    for index in range(random_starts):
        if index % 2 == 0:
            starts.append(np.eye(count)[rng.integers(count)])
        else:
            starts.append(rng.dirichlet(np.ones(count)))
    return starts


def optimize_weights(coverage: CoverageModel, component_phi: np.ndarray, *,
                     starts: list[np.ndarray], lower: np.ndarray, upper: np.ndarray,
                     settings: OptimizerSettings) -> tuple[np.ndarray, float, int]:
    """Maximize P_t(w) of one t_k over {lower <= w <= upper, sum w = 1} from several starts.

    P_t is not concave in w and its maxima are often vertices (all sensors on one component),
    so every vertex (projected onto the bounds) is evaluated and the best one is one more
    start. The objective is -P_t / P_t(start 0), so SLSQP's tolerance is relative. The best
    feasible point evaluated is kept, so the result is never worse than any start or vertex;
    an SLSQP result off the feasible set is projected onto it and evaluated.

    Returns:
        The best weights, their P_t and the number of objective evaluations.
    """
    count = len(lower)
    reference = max(coverage.probability(component_phi, starts[0]), 1e-300)
    evaluations = 0
    best_weights, best_value = np.full(count, math.nan), -math.inf

    def feasible(weights: np.ndarray) -> bool:
        return bool(abs(np.sum(weights) - 1.0) <= FEASIBILITY_TOLERANCE
                    and np.all(weights >= lower - FEASIBILITY_TOLERANCE)
                    and np.all(weights <= upper + FEASIBILITY_TOLERANCE))

    def keep(weights: np.ndarray, value: float) -> None:
        nonlocal best_weights, best_value
        if value > best_value and feasible(weights):
            best_weights, best_value = np.clip(weights, lower, upper), value

    def objective(weights: np.ndarray) -> tuple[float, np.ndarray]:
        nonlocal evaluations
        evaluations += 1
        value, gradient = coverage.probability_and_gradient(component_phi, weights)
        keep(weights, value)
        return -value / reference, -gradient / reference

    constraint = {'type': 'eq', 'fun': lambda weights: np.sum(weights) - 1.0,
                  'jac': lambda weights: np.ones(count)}
    vertices = [project_to_bounds_simplex(unit, lower, upper) for unit in np.eye(count)]
    values = [coverage.probability(component_phi, vertex) for vertex in vertices]
    for vertex, value in zip(vertices, values):
        keep(vertex, value)
    for start in starts + [vertices[int(np.argmax(values))]]:
        solution = minimize(objective, project_to_bounds_simplex(start, lower, upper),
                            jac=True, method='SLSQP', bounds=list(zip(lower, upper)),
                            constraints=[constraint],
                            options={'ftol': settings.tolerance,
                                     'maxiter': settings.max_iterations})
        if not feasible(solution.x):
            projected = project_to_bounds_simplex(solution.x, lower, upper)
            keep(projected, coverage.probability(component_phi, projected))
    best_weights = best_weights / best_weights.sum()
    return best_weights, coverage.probability(component_phi, best_weights), evaluations


def _sweep_step(coverage: CoverageModel, phi: np.ndarray, *, previous: np.ndarray | None,
                max_change: float | None, settings: OptimizerSettings,
                rng: np.random.Generator) -> tuple[np.ndarray, float, int]:
    """Optimize one t_k, within max_change of the neighbour already fixed (if any)."""
    count = phi.shape[0]
    lower, upper = np.zeros(count), np.ones(count)
    if max_change is not None and previous is not None:
        lower = np.maximum(previous - max_change, 0.0)
        upper = np.minimum(previous + max_change, 1.0)
    starts = starting_points(count, previous=previous, random_starts=settings.random_starts,
                             rng=rng)
    return optimize_weights(coverage, phi, starts=starts, lower=lower, upper=upper,
                            settings=settings)


def _mean_probability(coverage: CoverageModel, phis: list[np.ndarray],
                      weights: np.ndarray) -> float:
    """Time-integrated P_t of (M, m) weights: the mean over the collocation times."""
    return float(np.mean([coverage.probability(phi, row) for phi, row in zip(phis, weights)]))


def coupled_weights(coverage: CoverageModel, phis: list[np.ndarray], forward: np.ndarray, *,
                    settings: OptimizerSettings, rng: np.random.Generator
                    ) -> tuple[np.ndarray, int]:
    """Improve a forward greedy coupled solution (M, m): a backward sweep, then a joint polish.

    The backward sweep optimizes t_M first and each earlier t_k within max_change of t_k+1
    (it wins when the best weights late in the mission differ from the early ones); the better
    sweep then starts the joint SLSQP solve of polish_coupled if settings.joint_coupling.

    Returns:
        The best feasible (M, m) weights found and the number of objective evaluations.
    """
    delta = settings.max_weight_change_per_step
    assert delta is not None
    backward = np.empty_like(forward)
    evaluations = 0
    following: np.ndarray | None = None
    for index in reversed(range(len(phis))):
        backward[index], _, used = _sweep_step(coverage, phis[index], previous=following,
                                               max_change=delta, settings=settings, rng=rng)
        evaluations += used
        following = backward[index]
    best = max((forward, backward), key=lambda rows: _mean_probability(coverage, phis, rows))
    if settings.joint_coupling and len(phis) > 1:
        best, used = polish_coupled(coverage, phis, best, max_change=delta, settings=settings)
        evaluations += used
    return best, evaluations


def polish_coupled(coverage: CoverageModel, phis: list[np.ndarray], weights: np.ndarray, *,
                   max_change: float, settings: OptimizerSettings) -> tuple[np.ndarray, int]:
    """Solve the coupled NLP 10-12 over all (M, m) weights at once, from a feasible start.

    Maximizes the time-integrated P_t = mean_k P_t(w_k) subject to sum_i w_ik = 1,
    0 <= w_ik <= 1 and |w_ik - w_i,k-1| <= max_change (linear constraints), by SLSQP with the
    analytic gradient; returns the start unchanged unless the solver finds a better feasible
    point.

    Returns:
        The (M, m) weights and the number of objective evaluations.
    """
    steps, count = weights.shape
    reference = max(_mean_probability(coverage, phis, weights), 1e-300)
    evaluations = 0

    def objective(flat: np.ndarray) -> tuple[float, np.ndarray]:
        nonlocal evaluations
        evaluations += 1
        pairs = [coverage.probability_and_gradient(phi, row)
                 for phi, row in zip(phis, flat.reshape(steps, count))]
        value = np.mean([value for value, _ in pairs])
        gradient = np.concatenate([gradient for _, gradient in pairs]) / steps
        return -value / reference, -gradient / reference

    sums = np.kron(np.eye(steps), np.ones(count))                        # (M, M m)
    differences = np.kron(np.eye(steps - 1, steps, 1) - np.eye(steps - 1, steps),
                          np.eye(count))                                  # ((M-1) m, M m)
    constraints = [
        {'type': 'eq', 'fun': lambda flat: sums @ flat - 1.0, 'jac': lambda flat: sums},
        {'type': 'ineq', 'fun': lambda flat: max_change - differences @ flat,
         'jac': lambda flat: -differences},
        {'type': 'ineq', 'fun': lambda flat: max_change + differences @ flat,
         'jac': lambda flat: differences}]
    solution = minimize(objective, weights.ravel(), jac=True, method='SLSQP',
                        bounds=[(0.0, 1.0)] * weights.size, constraints=constraints,
                        options={'ftol': settings.tolerance, 'maxiter': settings.max_iterations})
    candidate = np.clip(solution.x.reshape(steps, count), 0.0, 1.0)
    candidate /= candidate.sum(axis=1, keepdims=True)
    feasible = np.all(np.abs(np.diff(candidate, axis=0)) <= max_change + FEASIBILITY_TOLERANCE)
    start_value = _mean_probability(coverage, phis, weights)
    better = _mean_probability(coverage, phis, candidate) > start_value
    return (candidate if feasible and better else weights), evaluations


TRUST_REGION_ACCEPT = 0.1
"""An SLP step is taken when P_t gains at least this share of what its linearization predicted
(else the trust region shrinks four-fold)."""

TRUST_REGION_EXPAND = 0.75
"""The trust region doubles after a step that gains this share of its prediction and moves at
least half the region's radius."""

MIN_TRUST_RADIUS = 1e-6
"""The SLP stops when its trust region (max |w_ik - w_ik'| per step) shrinks below this."""

REACHABLE_STARTS = 3
"""The reachable NLP's SLP runs from this many of its best candidate starts."""


def _mean_probability_and_gradient(coverage: CoverageModel, phis: list[np.ndarray],
                                   weights: np.ndarray) -> tuple[float, np.ndarray]:
    """Time-integrated P_t of (M, m) weights (objective of NLP 10) and its gradient (M, m)."""
    pairs = [coverage.probability_and_gradient(phi, row) for phi, row in zip(phis, weights)]
    return (float(np.mean([value for value, _ in pairs])),
            np.array([gradient for _, gradient in pairs]) / len(phis))


def reachable_weights(coverage: CoverageModel, phis: list[np.ndarray], reachable: ReachableSet,
                      paper_weights: np.ndarray, *, settings: OptimizerSettings
                      ) -> tuple[np.ndarray, int]:
    """Solve the reachable NLP: max mean_k P_t(w_k) (eq. 10) over the schedules of reachable
    (the transport constraints, 11-12 and any coupling), by sequential linear programming.

    SLSQP cannot take the transport plans (about 2,600 variables for m = 12, M = 18, n = 12:
    its dense subproblem costs seconds per iteration) and an inner LP would make the constraint
    non-smooth; the LP of reachable keeps them exact. P_t rewards packing the sensors on one
    component, so the candidate starts put as much mass as the fleet can carry, as early as it
    can, on one component each, or on the paper's solution paper_weights; the SLP (see
    _sequential_lp) runs from the REACHABLE_STARTS best of them.

    Returns:
        The best (M, m) weights and the number of objective evaluations.
    """
    steps, count = paper_weights.shape
    targets = [paper_weights] + [np.tile(unit, (steps, 1)) for unit in np.eye(count)]
    candidates = [reachable.maximize(target) for target in targets]
    values = [_mean_probability(coverage, phis, candidate) for candidate in candidates]
    solutions = [_sequential_lp(coverage, phis, reachable, candidates[index], settings=settings)
                 for index in np.argsort(values)[::-1][:REACHABLE_STARTS]]
    weights = max(solutions, key=lambda solution: solution[1])[0]
    return weights, sum(solution[2] for solution in solutions)


def _sequential_lp(coverage: CoverageModel, phis: list[np.ndarray], reachable: ReachableSet,
                   start: np.ndarray, *, settings: OptimizerSettings
                   ) -> tuple[np.ndarray, float, int]:
    """Trust-region SLP from a reachable start: (weights, time-integrated P_t, evaluations).

    Stops when the linearized gain within the trust region is below settings.tolerance times
    P_t (a stationary point), when the region shrinks below MIN_TRUST_RADIUS, or after
    settings.max_iterations steps.
    """
    weights = start
    value, gradient = _mean_probability_and_gradient(coverage, phis, weights)
    evaluations, radius = 1, 1.0
    for _ in range(settings.max_iterations):
        candidate = reachable.maximize(gradient, lower=np.maximum(weights - radius, 0.0),
                                       upper=np.minimum(weights + radius, 1.0))
        predicted = float(np.sum(gradient * (candidate - weights)))
        if predicted <= settings.tolerance * value:
            break
        candidate_value, candidate_gradient = _mean_probability_and_gradient(coverage, phis,
                                                                             candidate)
        evaluations += 1
        gained = (candidate_value - value) / predicted
        if gained >= TRUST_REGION_ACCEPT:
            at_edge = np.max(np.abs(candidate - weights)) >= 0.5 * radius
            weights, value, gradient = candidate, candidate_value, candidate_gradient
            if gained >= TRUST_REGION_EXPAND and at_edge:
                radius = min(2.0 * radius, 1.0)
        else:
            radius /= 4.0
            if radius < MIN_TRUST_RADIUS:
                break
    return weights, value, evaluations


def collocation_phi(schedule: MixtureSchedule, coverage: CoverageModel, index: int) -> np.ndarray:
    """The coverage factors phi_i (m, J, A) of the components at t_k (eq. 7), k = index + 1:
    the NLP's costly input, the same for any weights and fleet size."""
    count = schedule.component_count
    return coverage.component_phi(schedule.snapshot(float(schedule.times_s[index]),
                                                    np.full(count, 1.0 / count)))


def optimize_schedule(schedule: MixtureSchedule, coverage: CoverageModel, *,
                      settings: OptimizerSettings, rng: np.random.Generator,
                      progress: ProgressCallback | None = None,
                      phis: Sequence[np.ndarray] | None = None) -> OptimizationResult:
    """Solve NLP 10-12 over the (M, m) weights, one collocation time after the other.

    Without coupling the time-integrated P_t is a sum of independent terms, one per t_k, so
    solving each t_k alone solves the NLP exactly. With max_weight_change_per_step = delta the
    weights at t_k are bounded to [w_k-1 - delta, w_k-1 + delta] around the optimum already
    found at t_k-1 (a forward greedy sweep, which progress reports), then improved by
    coupled_weights (a backward sweep and a joint polish of all (M, m) weights). With
    settings.reachable_from (optimizer.reachability) the sweep's solution, the paper's, is
    replaced by reachable_weights': the best schedule the fleet can follow from its start at
    its speed (core.reachability), within any coupling too. With settings.mission_from
    (optimizer.objective: mission) that solution competes with each component held alone
    (core.reachability.component_holds), and the one the fleet, moving from its start at its
    speed, detects most with over the mission is kept (best_for_mission): eq. 10 credits
    f*(t_k) whether or not the fleet can be there, this objective prices the transit from the
    deployment instead of bounding it. With settings.enabled false the
    schedule's own weights are kept and only evaluated (the paper's Section V runs its mission
    on equal weights, 1/12 each). phis, collocation_phi of every t_k if already computed (a node
    that replans keeps them), are used instead of computing them again.
    """
    began = time.perf_counter()
    count = schedule.component_count
    uniform = np.full(count, 1.0 / count)
    weights = np.empty((schedule.collocation_count, count))
    optimized = np.empty(schedule.collocation_count)
    uniform_probability = np.empty(schedule.collocation_count)
    evaluations = 0
    previous: np.ndarray | None = None
    delta = settings.max_weight_change_per_step
    reachable = settings.reachable_from is not None and settings.enabled
    kept_phis = []
    for index in range(schedule.collocation_count):
        phi = collocation_phi(schedule, coverage, index) if phis is None else phis[index]
        if delta is not None or reachable or settings.mission_from is not None:
            kept_phis.append(phi)
        uniform_probability[index] = coverage.probability(phi, uniform)
        if settings.enabled:
            weights[index], optimized[index], used = _sweep_step(
                coverage, phi, previous=previous, max_change=delta, settings=settings, rng=rng)
        else:
            weights[index] = schedule.weights[index]
            optimized[index], used = coverage.probability(phi, weights[index]), 0
        evaluations += used
        previous = weights[index]
        if progress is not None:
            progress(index, schedule.collocation_count, optimized[index],
                     uniform_probability[index])
    if reachable:
        reachable_set = ReachableSet(schedule, settings.reachable_from, max_weight_change=delta)
        weights, used = reachable_weights(coverage, kept_phis, reachable_set, weights,
                                          settings=settings)
        evaluations += used
    elif delta is not None and settings.enabled:
        weights, used = coupled_weights(coverage, kept_phis, weights, settings=settings, rng=rng)
        evaluations += used
    mission = settings.mission_from is not None and settings.enabled
    if mission:
        weights = best_for_mission(coverage, schedule, [weights] + component_holds(
            schedule, settings.mission_from.speed_mps), settings.mission_from)[0]
    if (delta is not None or reachable or mission) and settings.enabled:
        optimized = np.array([coverage.probability(phi, row)
                              for phi, row in zip(kept_phis, weights)])
    return OptimizationResult(schedule=schedule.with_weights(weights),
                              optimized_probability=optimized,
                              uniform_probability=uniform_probability,
                              evaluations=evaluations, elapsed_s=time.perf_counter() - began)


REPLAN_MARGIN = 0.01
"""With the mission objective a replan leaves the plan in force unless another candidate is
predicted to detect more than this share more: the prediction is optimistic (straight paths),
and a fleet turned toward another component for less only loses its way (on the paper's
mission it swapped components at 6 h for a predicted 0.2 %, and back at 7 h)."""


def replan_schedule(result: OptimizationResult, coverage: CoverageModel,
                    phis: Sequence[np.ndarray], start: FleetStart, *,
                    settings: OptimizerSettings) -> OptimizationResult:
    """Receding-horizon replan (issue 18): the reachable NLP (or the mission objective's choice)
    solved again over the collocation times after start.time_s, from where the fleet is then;
    the weights at and before it kept.

    start (the active AUVs, 1/n of the mass each) is the origin of the transport constraints
    (core.reachability), and n the sensor count of P_t (eq. 8) too, so that a fleet that lost
    AUVs gets the PDF that n AUVs detect most with; phi (eq. 7) does not depend on n, so phis
    (collocation_phi of every t_k, computed once) serve any fleet. The current plan's later
    weights are reachable_weights' paper_weights candidate. A coupling
    (max_weight_change_per_step) binds among the re-solved times only, not between the last
    kept row and the first re-solved one: the transport constraints start from the fleet.
    With optimizer.objective mission the re-solved rows, the current plan's and each component
    held alone compete by what the fleet, moving from start, detects over the rest of the
    mission (best_for_mission; the current plan stays unless beaten by REPLAN_MARGIN); without
    reachability only they do.

    Returns:
        result itself if no collocation time is after start.time_s; else the whole schedule with
        the later rows re-solved and their P_t (optimized and with uniform weights) for n AUVs,
        the earlier rows and P_t kept bit for bit; evaluations and elapsed_s are the replan's.

    Raises:
        ValueError: for a start without AUVs or phis not one per t_k, or if an LP fails.
    """
    schedule = result.schedule
    later = schedule.later_count(start.time_s)
    if later == 0:
        return result
    if len(start.positions_m) == 0:
        raise ValueError('start: no active AUV to replan from')
    if len(phis) != schedule.collocation_count:
        raise ValueError(f'phis: {len(phis)} for {schedule.collocation_count} collocation times')
    began = time.perf_counter()
    coverage = coverage.with_sensor_count(len(start.positions_m))
    kept = schedule.collocation_count - later
    later_phis = list(phis[kept:])
    horizon = schedule.after(start.time_s)
    candidates, evaluations = [horizon.weights], 0
    if settings.reachable_from is not None:
        reachable = ReachableSet(horizon, start,
                                 max_weight_change=settings.max_weight_change_per_step)
        resolved, evaluations = reachable_weights(coverage, later_phis, reachable,
                                                  horizon.weights, settings=settings)
        candidates.append(resolved)
    weights = candidates[-1]
    if settings.mission_from is not None:
        weights = best_for_mission(coverage, horizon, candidates + component_holds(
            horizon, start.speed_mps), start, margin=REPLAN_MARGIN)[0]
    count = schedule.component_count
    optimized = result.optimized_probability.copy()
    uniform = result.uniform_probability.copy()
    optimized[kept:] = [coverage.probability(phi, row) for phi, row in zip(later_phis, weights)]
    uniform[kept:] = [coverage.probability(phi, np.full(count, 1.0 / count))
                      for phi in later_phis]
    return OptimizationResult(schedule=schedule.with_later_weights(start.time_s, weights),
                              optimized_probability=optimized, uniform_probability=uniform,
                              evaluations=evaluations, elapsed_s=time.perf_counter() - began)
