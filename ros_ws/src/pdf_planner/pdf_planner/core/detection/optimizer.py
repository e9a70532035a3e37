"""Mixing-proportion optimizer of NLP 10-12: maximize P_t over the weights w_ik at every
collocation time (core.detection.slsqp), coupled (coupling) or reachable (slp), and the
receding-horizon replans of the reachable and mission variants."""
from __future__ import annotations

import time
from typing import Callable, Sequence

import numpy as np

from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.detection.coupling import coupled_weights, sweep_step
from pdf_planner.core.detection.coverage import CoverageModel
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings
from pdf_planner.core.detection.reachability import (FleetStart, ReachableSet, best_for_mission,
                                                     component_holds)
from pdf_planner.core.detection.results import OptimizationResult
from pdf_planner.core.detection.slp import reachable_weights

ProgressCallback = Callable[[int, int, float, float], None]
"""progress(k, M, optimized P_t(t_k), uniform P_t(t_k)), called after each collocation time."""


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
            weights[index], optimized[index], used = sweep_step(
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
    """Receding-horizon replan: the reachable NLP (or the mission objective's choice)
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
