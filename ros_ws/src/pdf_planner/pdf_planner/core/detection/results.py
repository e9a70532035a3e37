"""The NLP's result, and its disk cache keyed by everything the result depends on."""
from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings
from pdf_planner.core.scenario import Scenario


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
           **{name: asdict(getattr(scenario.settings, name)) for name in CACHE_SECTIONS}}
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
