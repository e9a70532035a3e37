"""The coupled NLP: weights that change by at most max_weight_change_per_step between
collocation times, by a forward sweep, a backward sweep and a joint polish."""
from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from pdf_planner.core.detection.coverage import CoverageModel
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings
from pdf_planner.core.detection.slsqp import (FEASIBILITY_TOLERANCE, optimize_weights,
                                              starting_points)


def sweep_step(coverage: CoverageModel, phi: np.ndarray, *, previous: np.ndarray | None,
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


def mean_probability(coverage: CoverageModel, phis: list[np.ndarray],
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
        backward[index], _, used = sweep_step(coverage, phis[index], previous=following,
                                              max_change=delta, settings=settings, rng=rng)
        evaluations += used
        following = backward[index]
    best = max((forward, backward), key=lambda rows: mean_probability(coverage, phis, rows))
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
    reference = max(mean_probability(coverage, phis, weights), 1e-300)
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
    start_value = mean_probability(coverage, phis, weights)
    better = mean_probability(coverage, phis, candidate) > start_value
    return (candidate if feasible and better else weights), evaluations
