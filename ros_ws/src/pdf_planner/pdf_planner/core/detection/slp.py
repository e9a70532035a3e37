"""The reachable NLP: the transport constraints of core.detection.reachability are linear,
so NLP 10 is solved over them by a trust-region sequential linear program."""
from __future__ import annotations

import numpy as np

from pdf_planner.core.detection.coupling import mean_probability
from pdf_planner.core.detection.coverage import CoverageModel
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings
from pdf_planner.core.detection.reachability import ReachableSet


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


def mean_probability_and_gradient(coverage: CoverageModel, phis: list[np.ndarray],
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

    SLSQP cannot take the transport plans (thousands of variables for the paper's m, M and n,
    in a dense subproblem) and an inner LP would make the constraint
    non-smooth; the LP of reachable keeps them exact. P_t rewards packing the sensors on one
    component, so the candidate starts put as much mass as the fleet can carry, as early as it
    can, on one component each, or on the paper's solution paper_weights; the SLP (see
    sequential_lp) runs from the REACHABLE_STARTS best of them.

    Returns:
        The best (M, m) weights and the number of objective evaluations.
    """
    steps, count = paper_weights.shape
    targets = [paper_weights] + [np.tile(unit, (steps, 1)) for unit in np.eye(count)]
    candidates = [reachable.maximize(target) for target in targets]
    values = [mean_probability(coverage, phis, candidate) for candidate in candidates]
    solutions = [sequential_lp(coverage, phis, reachable, candidates[index], settings=settings)
                 for index in np.argsort(values)[::-1][:REACHABLE_STARTS]]
    weights = max(solutions, key=lambda solution: solution[1])[0]
    return weights, sum(solution[2] for solution in solutions)


def sequential_lp(coverage: CoverageModel, phis: list[np.ndarray], reachable: ReachableSet,
                  start: np.ndarray, *, settings: OptimizerSettings
                  ) -> tuple[np.ndarray, float, int]:
    """Trust-region SLP from a reachable start: (weights, time-integrated P_t, evaluations).

    Stops when the linearized gain within the trust region is below settings.tolerance times
    P_t (a stationary point), when the region shrinks below MIN_TRUST_RADIUS, or after
    settings.max_iterations steps.
    """
    weights = start
    value, gradient = mean_probability_and_gradient(coverage, phis, weights)
    evaluations, radius = 1, 1.0
    for _ in range(settings.max_iterations):
        candidate = reachable.maximize(gradient, lower=np.maximum(weights - radius, 0.0),
                                       upper=np.minimum(weights + radius, 1.0))
        predicted = float(np.sum(gradient * (candidate - weights)))
        if predicted <= settings.tolerance * value:
            break
        candidate_value, candidate_gradient = mean_probability_and_gradient(coverage, phis,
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
