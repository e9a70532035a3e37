"""Where the fleet starts: the scenario's `fleet.initial_positions` rule.

* `listed` (the default): `fleet.initial_positions_m`, one point per AUV, as in the paper's
  Fig. 5a ("deployed at arbitrary locations");
* `grid`: n points of a lattice of cells over W, the cells' centres that lie clear of the
  obstacles, spread evenly over them (deterministic): a fleet of any size without a list;
* `sampled`: n points drawn from the goal PDF at t_0, f*(x, t_0), seeded by the scenario seed
  and `fleet.sampling_draw` (draw_rng), "the other possibility" of Sec. V ("first place the
  sensors at a set of n initial positions sampled from f(x, 0)"). The simulator draws them once
  the mixture_optimizer has published the first snapshot, so they follow the optimized weights.
  Draw d of one scenario is always the same fleet, and draws 0, 1, ... are independent: a
  sampled deployment is compared as the mean over draws, not as one lucky or unlucky draw.

Either way every position lies in W, clear of the obstacles by `fleet.clearance_m` (and at least
planner.auv_radius_m, where a collision begins) and of the others by more than the collision
distance, so that no AUV is lost at t_0; sampled positions keep the clearance from the walls too.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

import numpy as np

from pdf_planner.core.geometry.polygons import polygon_distances
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.scenario import Roi, Scenario, ScenarioError
from pdf_planner.core.vehicle.sensing import scenario_polygons

SAMPLING_ROUNDS = 1000
"""Rounds of redrawing before a sampled deployment gives up."""


def draw_rng(seed: int, draw: int) -> np.random.Generator:
    """The generator of sampled draw `draw` of a scenario seeded `seed`: numpy's default_rng of
    the seed for draw 0 (the deployment before draws were numbered), of (seed, draw) after."""
    return np.random.default_rng(seed if draw == 0 else (seed, draw))


def sample_positions(mixture: GaussianMixture, *, count: int, seed: int,
                     polygons: Sequence[np.ndarray], clearance_m: float,
                     separation_m: float, draw: int = 0) -> np.ndarray:
    """count positions (count, 2) [m] drawn from mixture, deterministic from seed and draw.

    Draws within clearance_m of an obstacle or of the ROI walls, or within separation_m of an
    earlier draw, are redrawn.

    Raises:
        ValueError: if SAMPLING_ROUNDS rounds of redrawing do not place every AUV.
    """
    rng = draw_rng(seed, draw)
    roi = mixture.roi
    placed: list[np.ndarray] = []
    for _ in range(SAMPLING_ROUNDS):
        for point in mixture.sample(count, rng):
            if (wall_distance(point, roi) > clearance_m
                    and all(polygon_distances(point, polygon) > clearance_m
                            for polygon in polygons)
                    and all(np.hypot(*(point - other)) > separation_m for other in placed)):
                placed.append(point)
            if len(placed) == count:
                return np.array(placed)
    raise ValueError(f'could not place {count} AUVs from the goal PDF {clearance_m:g} m clear '
                     f'of the obstacles and walls and {separation_m:g} m apart')


def grid_positions(roi: Roi, *, count: int, polygons: Sequence[np.ndarray],
                   clearance_m: float, separation_m: float) -> np.ndarray:
    """count positions (count, 2) [m] at centres of a lattice of near-square cells over W.

    The lattice is refined until count centres lie farther than clearance_m from every
    obstacle; count of them, evenly spaced in row-major order, are taken.

    Raises:
        ValueError: if the cells would have to be no larger than separation_m.
    """
    columns = max(1, math.ceil(math.sqrt(count * roi.length_x_m / roi.length_y_m)))
    while True:
        rows = max(1, math.ceil(columns * roi.length_y_m / roi.length_x_m))
        cell_m = min(roi.length_x_m / columns, roi.length_y_m / rows)
        if cell_m <= separation_m:
            raise ValueError(f'fleet.initial_positions: grid cannot place {count} AUVs more than '
                             f'{separation_m:g} m apart and {clearance_m:g} m clear of the '
                             'obstacles')
        xs = (np.arange(columns) + 0.5) * roi.length_x_m / columns
        ys = (np.arange(rows) + 0.5) * roi.length_y_m / rows
        centres = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        clear = np.ones(len(centres), dtype=bool)
        for polygon in polygons:
            clear &= polygon_distances(centres, polygon) > clearance_m
        free = centres[clear]
        if len(free) >= count:
            return free[np.linspace(0, len(free) - 1, count).round().astype(int)]
        columns += 1


def wall_distance(point: np.ndarray, roi: Roi) -> float:
    """Distance [m] from a point inside W to the nearest ROI wall (negative outside)."""
    return float(min(point[0], roi.length_x_m - point[0], point[1], roi.length_y_m - point[1]))


@dataclass(frozen=True)
class Deployment:
    """The validated `fleet` fields that say where the AUVs start."""

    rule: str
    count: int
    seed: int
    draw: int                     # sampled: which draw of f*(x, t_0) (fleet.sampling_draw)
    clearance_m: float            # from obstacles (sampled: and the walls), >= the AUV radius
    separation_m: float           # AUVs start farther apart than this (collision distance)
    polygons: tuple[np.ndarray, ...]
    listed_m: np.ndarray | None   # (count, 2) for the listed and grid rules

    @property
    def needs_goal_pdf(self) -> bool:
        """Whether the positions depend on f*(x, t_0)."""
        return self.rule == 'sampled'

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> Deployment:
        """Validate fleet.initial_positions (and its positions, if listed).

        Raises:
            ScenarioError: naming the field and the AUV at fault.
        """
        settings = scenario.settings
        fleet = settings.fleet
        count, rule = fleet.count, fleet.initial_positions
        clearance = max(fleet.clearance_m, settings.planner.auv_radius_m)
        separation = settings.obstacles.collision_distance_m
        try:
            polygons = tuple(scenario_polygons(scenario))
        except ValueError as error:
            raise ScenarioError(str(error)) from None
        draw = fleet.sampling_draw
        listed = None
        if rule == 'listed':
            if fleet.initial_positions_m is None:
                raise ScenarioError('fleet.initial_positions_m: missing (fleet.initial_positions '
                                    'is listed); list the starts, or deploy by a rule: grid or '
                                    'sampled')
            listed = np.array(fleet.initial_positions_m, dtype=float)
            if len(listed) != count:
                raise ScenarioError(
                    f'fleet.initial_positions_m: {len(listed)} positions listed for '
                    f'fleet.count = {count}; list {count}, or deploy by a rule: '
                    'fleet.initial_positions: grid or sampled')
            check_positions(listed, roi=scenario.roi, polygons=polygons,
                            clearance_m=clearance, separation_m=separation,
                            field='fleet.initial_positions_m')
        elif rule == 'grid':
            try:
                listed = grid_positions(scenario.roi, count=count, polygons=polygons,
                                        clearance_m=clearance, separation_m=separation)
            except ValueError as error:
                raise ScenarioError(str(error)) from None
        return cls(rule=rule, count=count, seed=scenario.seed, draw=draw, clearance_m=clearance,
                   separation_m=separation, polygons=polygons, listed_m=listed)

    def positions(self, goal_pdf: GaussianMixture | None = None) -> np.ndarray:
        """(count, 2) initial positions [m]; goal_pdf is f*(x, t_0), needed if sampled.

        Raises:
            ValueError: sampled without a goal PDF, or if the sampling cannot place the fleet.
        """
        if self.listed_m is not None:
            return self.listed_m.copy()
        if goal_pdf is None:
            raise ValueError('fleet.initial_positions: sampled needs the goal PDF f*(x, t_0)')
        return self.sampled(goal_pdf, self.draw)

    def sampled(self, goal_pdf: GaussianMixture, draw: int) -> np.ndarray:
        """(count, 2) positions of sampled draw `draw` from goal_pdf, whatever the rule: the
        fleet `fleet.initial_positions: sampled` with `fleet.sampling_draw: draw` starts at."""
        return sample_positions(goal_pdf, count=self.count, seed=self.seed,
                                polygons=self.polygons, clearance_m=self.clearance_m,
                                separation_m=self.separation_m, draw=draw)


def check_positions(positions_m: np.ndarray, *, roi: Roi, polygons: Sequence[np.ndarray],
                    clearance_m: float, separation_m: float, field: str) -> None:
    """Raise ScenarioError naming field[i] for a start outside W, within clearance_m of an
    obstacle, or within separation_m of an earlier AUV's start."""
    for index, point in enumerate(positions_m):
        if not roi.contains(point):
            raise ScenarioError(f'{field}[{index}]: {point.tolist()} lies outside the ROI W')
        for obstacle, polygon in enumerate(polygons):
            distance = float(polygon_distances(point, polygon))
            if distance <= clearance_m:
                where = 'inside' if distance < 0.0 else f'{distance:g} m from'
                raise ScenarioError(f'{field}[{index}]: {point.tolist()} lies {where} '
                                    f'obstacles.polygons_m[{obstacle}]')
        for other in range(index):
            gap = float(np.hypot(*(point - positions_m[other])))
            if gap <= separation_m:
                raise ScenarioError(f'{field}[{index}]: {gap:g} m from AUV {other}, not more '
                                    f'than the collision distance {separation_m:g} m')
