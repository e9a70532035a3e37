"""Mixing-proportion optimizer of NLP 10-12: maximize P_t over the weights w_ik by SLSQP."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.optimize import minimize

from pdf_planner.core.coverage import CoverageModel
from pdf_planner.core.mixture import MixtureSchedule
from pdf_planner.core.scenario import Scenario, as_float, as_int, require


@dataclass(frozen=True)
class OptimizerSettings:
    """Options of the multi-start SLSQP solve (scenario section `optimizer`)."""

    random_starts: int = 4                        # random vertices and interior points per t_k
    max_weight_change_per_step: float | None = None  # coupling: max |w_ik - w_i,k-1|, or None
    tolerance: float = 1e-10                      # SLSQP ftol on P_t / P_t(uniform)
    max_iterations: int = 100                     # SLSQP iterations per start

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> OptimizerSettings:
        """Validate the scenario's `optimizer` section.

        Raises:
            ScenarioError: naming the offending field.
        """
        section = scenario.section('optimizer')
        change = require(section, 'max_weight_change_per_step', 'optimizer')
        return cls(
            random_starts=as_int(require(section, 'random_starts', 'optimizer'),
                                 'optimizer.random_starts', minimum=0),
            max_weight_change_per_step=None if change is None else as_float(
                change, 'optimizer.max_weight_change_per_step', strictly_positive=True,
                maximum=1.0),
            tolerance=as_float(section.get('tolerance', cls.tolerance), 'optimizer.tolerance',
                               strictly_positive=True),
            max_iterations=as_int(section.get('max_iterations', cls.max_iterations),
                                  'optimizer.max_iterations', minimum=1))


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


FEASIBILITY_TOLERANCE = 1e-9
"""How far a point may miss sum w = 1 or its bounds and still count as feasible."""

ProgressCallback = Callable[[int, int, float, float], None]
"""progress(k, M, optimized P_t(t_k), uniform P_t(t_k)), called after each collocation time."""


def project_to_bounds_simplex(point: np.ndarray, lower: np.ndarray,
                              upper: np.ndarray) -> np.ndarray:
    """Euclidean projection onto {lower <= w <= upper, sum w = 1} (which must be non-empty)."""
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

    The objective is -P_t / P_t(start 0), so SLSQP's tolerance is relative. The best feasible
    point the solver evaluates (starts included) is kept, so the result is never worse than
    any start; an SLSQP result off the feasible set is projected onto it and evaluated.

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
    for start in starts:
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


def optimize_schedule(schedule: MixtureSchedule, coverage: CoverageModel, *,
                      settings: OptimizerSettings, rng: np.random.Generator,
                      progress: ProgressCallback | None = None) -> OptimizationResult:
    """Solve NLP 10-12 over the (M, m) weights, one collocation time after the other.

    Without coupling the time-integrated P_t is a sum of independent terms, one per t_k, so
    solving each t_k alone solves the NLP exactly. With max_weight_change_per_step = delta the
    weights at t_k are bounded to [w_k-1 - delta, w_k-1 + delta] around the optimum already
    found at t_k-1 (a forward, greedy treatment of the coupling).
    """
    began = time.perf_counter()
    count = schedule.component_count
    uniform = np.full(count, 1.0 / count)
    weights = np.empty((schedule.collocation_count, count))
    optimized = np.empty(schedule.collocation_count)
    uniform_probability = np.empty(schedule.collocation_count)
    evaluations = 0
    previous: np.ndarray | None = None
    for index, time_s in enumerate(schedule.times_s):
        phi = coverage.component_phi(schedule.snapshot(float(time_s), uniform))
        uniform_probability[index] = coverage.probability(phi, uniform)
        lower, upper = np.zeros(count), np.ones(count)
        delta = settings.max_weight_change_per_step
        if delta is not None and previous is not None:
            lower = np.maximum(previous - delta, 0.0)
            upper = np.minimum(previous + delta, 1.0)
        starts = starting_points(count, previous=previous, random_starts=settings.random_starts,
                                 rng=rng)
        weights[index], optimized[index], used = optimize_weights(
            coverage, phi, starts=starts, lower=lower, upper=upper, settings=settings)
        evaluations += used
        previous = weights[index]
        if progress is not None:
            progress(index, schedule.collocation_count, optimized[index],
                     uniform_probability[index])
    return OptimizationResult(schedule=schedule.with_weights(weights),
                              optimized_probability=optimized,
                              uniform_probability=uniform_probability,
                              evaluations=evaluations, elapsed_s=time.perf_counter() - began)
