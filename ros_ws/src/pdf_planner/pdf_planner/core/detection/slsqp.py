"""NLP 10-12 at one collocation time: P_t over {lower <= w <= upper, sum w = 1} by
multi-start SLSQP, the vertices evaluated."""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

from pdf_planner.core.detection.coverage import CoverageModel
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings


FEASIBILITY_TOLERANCE = 1e-9
"""How far a point may miss sum w = 1 or its bounds and still count as feasible."""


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
