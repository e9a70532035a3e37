"""The artificial potential U of paper eq. 21 for one AUV and its gradient, term by term.

Units and scaling (nondimensionalization). The paper gives eta = 200, rho_0 = 10 km (AUVs) and
5 km (obstacles, boundary), w_f = 1 and sweeps w_E without stating units; in SI the terms are
incommensurate (f* ~ 1e-10 per m^2, eta / rho^2 ~ 1e-6 with rho in m). U is therefore made
dimensionless with three reference scales:

* lengths in kilometres, LENGTH_SCALE_M = 1000 m: rho~ = rho / 1 km in eqs. 16 and 18, so
  U_rep = eta / 2 (1 / rho~ - 1 / rho~_0)^2 is O(1) at rho ~ 5 km and grows steeply inside 2 km;
* the PDF scaled by the ROI area A = L1 L2: f~ = A f*, so a uniform density is 1 and a
  component of weight 1/12 and sigma 6 km peaks near 2.7 (eq. 15 uses pi~ = A pi);
* the velocity potential in units of V r (fleet.speed_mps times fleet.fov_radius_m): phi~ =
  phi / (V r), so grad~ phi~ = -(v / V)(1 km / r): a current as strong as the AUV drops phi~ by
  1 across one FOV radius.

With these, the PDF pulls at ~0.05-0.3 per km, the paper's ~0.27 m/s shelf current at 2 m/s
pushes at ~0.027 w_E per km and the repulsions dominate within ~4 km of an obstacle and ~7 km of
a peer. So w_E = 1 biases the PDF-following towards the current, w_E ~ 10 makes the current as
strong as the PDF's slopes and beyond it the AUVs ride the current; this reproduces the paper's
behaviour (AUVs on the modes with disjoint FOVs at w_f = 1, energy falling as w_E grows, w_f = 0
ignoring the PDF). Gradients are returned in 1/m, i.e. grad~ U / LENGTH_SCALE_M.

Cut-out of eq. 14. `hard` is the paper's L = 0 inside the FOV disks of the other AUVs at t_(k-1):
pi is discontinuous, its gradient is L grad f* almost everywhere, so the disk edge exerts no
force (an AUV glides into a peer's disk towards a shared mode, where pi and its pull vanish and
only eq. 18 keeps them apart; the FOVs then overlap). `smooth` keeps L = 0 inside the disk and
ramps L from 0 at r to 1 at r + cutout_smoothing_m with a C1 smoothstep: the ramp pushes AUVs off
each other's FOV, so with a ramp width ~ r they settle ~2r apart (disjoint FOVs), at the price of
one extra parameter and a slightly larger region of depleted density than the paper's.

Obstacles, eqs. 16-17: C-obstacles are the known convex polygons grown by the AUV radius (an exact
Minkowski sum with a disk, so rho = signed polygon distance - radius). The eq.-16 potential is
summed over each C-obstacle and each of the four ROI walls within rho_0; this equals eqs. 16-17
(rho to the union) whenever a single one is within rho_0, and keeps the gradient continuous where
two are (narrow passages, corners). Inside a C-obstacle rho is floored at RHO_FLOOR_M and the
gradient points out through the nearest edge.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np
from numba import njit

from pdf_planner.core.geometry.polygons import ConvexPolygons, polygon_distances_within
from pdf_planner.core.density.mixture import (FAR_FIELD_MIN_WEIGHT, GaussianMixture,
                                              density_and_gradient_at)
from pdf_planner.core.scenario import Roi, Scenario
from pdf_planner.core.scenario.settings import GoalSettings, PlannerSettings, choices_of

LENGTH_SCALE_M = 1000.0
"""Reference length of the nondimensional potential: distances are measured in km."""

RHO_FLOOR_M = 1.0
"""Distances below this (and inside a C-obstacle) are clamped here so U stays finite."""

Current = np.ndarray | tuple[float, float]
"""A current velocity (u, v) [m/s]: a (2,) array, or the pair a current window answers with."""

PLANNER_DEFAULTS = PlannerSettings()
"""The `planner` section's defaults (core.settings)."""

CUTOUT_MODES = choices_of(PlannerSettings, 'cutout')

ATTRACTION_MODES = choices_of(PlannerSettings, 'attraction')
"""planner.attraction: eq. 15 alone, or with a far field (log-density pull, pull to a goal)."""

PAPER, LOG_DENSITY, GOALS = range(3)
"""ATTRACTION_MODES as the compiled terms take them."""


class _MixtureArrays(NamedTuple):
    """What the compiled attraction reads of a GaussianMixture."""

    means: np.ndarray
    precisions: np.ndarray
    scales: np.ndarray
    weights: np.ndarray


_NO_MIXTURE = _MixtureArrays(np.zeros((0, 2)), np.zeros((0, 2, 2)), np.zeros(0), np.zeros(0))
"""No snapshot yet: no component, no attraction."""


@dataclass(frozen=True)
class PlannerParams:
    """Weights and gains of eq. 21 plus the fleet quantities it needs."""

    attraction_weight: float       # w_f
    energy_weight: float           # w_E
    repulsion_gain: float          # eta, nondimensional (lengths in km)
    auv_influence_m: float         # rho_0 between AUVs
    obstacle_influence_m: float    # rho_0 from obstacles and the ROI boundary
    auv_radius_m: float            # grows obstacles into C-obstacles
    fov_radius_m: float            # r, FOV disks cut out by eq. 14
    speed_mps: float               # V, scale of the current in the flow term
    cutout: str = PLANNER_DEFAULTS.cutout
    cutout_smoothing_m: float = PLANNER_DEFAULTS.cutout_smoothing_m
    attraction: str = PLANNER_DEFAULTS.attraction
    far_field_pull: float = PLANNER_DEFAULTS.far_field_pull    # c: U per km
    goals: GoalSettings = PLANNER_DEFAULTS.goals

    def __post_init__(self) -> None:
        """Refuse values no potential can be built from."""
        for name in ('attraction_weight', 'energy_weight', 'repulsion_gain', 'auv_radius_m'):
            value = getattr(self, name)
            if not math.isfinite(value) or value < 0.0:
                raise ValueError(f'{name}: must be finite and >= 0, got {value!r}')
        for name in ('auv_influence_m', 'obstacle_influence_m', 'fov_radius_m', 'speed_mps',
                     'cutout_smoothing_m', 'far_field_pull'):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0.0:
                raise ValueError(f'{name}: must be finite and > 0, got {value!r}')
        if self.cutout not in CUTOUT_MODES:
            raise ValueError(f'cutout: expected one of {CUTOUT_MODES}, got {self.cutout!r}')
        if self.attraction not in ATTRACTION_MODES:
            raise ValueError(f'attraction: expected one of {ATTRACTION_MODES}, '
                             f'got {self.attraction!r}')

    @classmethod
    def from_scenario(cls, scenario: Scenario, *, attraction_weight: float | None = None,
                      energy_weight: float | None = None) -> PlannerParams:
        """The `planner` section with fleet.fov_radius_m and fleet.speed_mps.

        Args:
            scenario: the mission.
            attraction_weight: overrides planner.attraction_weight (w_f) if given.
            energy_weight: overrides planner.energy_weight (w_E) if given.
        """
        planner, fleet = scenario.settings.planner, scenario.settings.fleet
        return cls(
            attraction_weight=(planner.attraction_weight if attraction_weight is None
                               else attraction_weight),
            energy_weight=planner.energy_weight if energy_weight is None else energy_weight,
            repulsion_gain=planner.repulsion_gain, auv_influence_m=planner.auv_influence_m,
            obstacle_influence_m=planner.obstacle_influence_m,
            auv_radius_m=planner.auv_radius_m, fov_radius_m=fleet.fov_radius_m,
            speed_mps=fleet.speed_mps, cutout=planner.cutout,
            cutout_smoothing_m=planner.cutout_smoothing_m, attraction=planner.attraction,
            far_field_pull=planner.far_field_pull, goals=planner.goals)


@njit(cache=True)
def repulsive_potential(distance_m: float, gain: float,
                        influence_m: float) -> tuple[float, float]:
    """Eqs. 16 and 18: U = eta/2 (1/rho - 1/rho_0)^2 for rho <= rho_0, else 0, rho in km.

    Args:
        distance_m: distance rho [m]; below RHO_FLOOR_M (or negative) it is floored.
        gain: eta.
        influence_m: rho_0 [m].

    Returns:
        U (nondimensional) and dU/drho [1/m].
    """
    if distance_m > influence_m:
        return 0.0, 0.0
    rho = max(distance_m, RHO_FLOOR_M) / LENGTH_SCALE_M
    excess = 1.0 / rho - LENGTH_SCALE_M / influence_m
    return 0.5 * gain * excess * excess, -gain * excess / (rho * rho) / LENGTH_SCALE_M


@njit(cache=True)
def _likelihood_at(x: float, y: float, previous: np.ndarray, fov_radius_m: float,
                   smoothing_m: float, hard: bool) -> tuple[float, float, float]:
    """Eq. 14 at (x, y) over the FOV disks of previous (k, 2) [m], and its gradient [1/m].

    hard: L = 0 inside a disk, else 1. Smooth: each peer at distance d contributes the C1
    smoothstep s^2 (3 - 2 s), s = clip((d - r) / smoothing, 0, 1), and L is their product.
    """
    reach = fov_radius_m if hard else fov_radius_m + smoothing_m
    value = 1.0
    gradient_x = gradient_y = 0.0
    for peer in range(previous.shape[0]):
        offset_x = x - previous[peer, 0]
        offset_y = y - previous[peer, 1]
        squared = offset_x * offset_x + offset_y * offset_y
        if squared > reach * reach:
            continue
        if hard:
            return 0.0, 0.0, 0.0
        distance = math.sqrt(squared)
        ramp = min(max((distance - fov_radius_m) / smoothing_m, 0.0), 1.0)
        if ramp == 0.0:
            return 0.0, 0.0, 0.0
        shape = 3.0 - 2.0 * ramp
        value *= ramp * ramp * shape
        log_slope = 6.0 * (1.0 - ramp) / (smoothing_m * ramp * shape) / distance
        gradient_x += log_slope * offset_x
        gradient_y += log_slope * offset_y
    return value, value * gradient_x, value * gradient_y


@njit(cache=True)
def _log_density_slope(x: float, y: float, means: np.ndarray, precisions: np.ndarray,
                       scales: np.ndarray, weights: np.ndarray, length_x_m: float,
                       length_y_m: float) -> tuple[float, float, float]:
    """grad log f* at (x, y) [1/m] by log-sum-exp over the components of weight at least
    FAR_FIELD_MIN_WEIGHT: finite however far the point is from every mode (where f* itself
    underflows). Returns (1, gradient) inside W, (0, 0, 0) outside it."""
    if not (0.0 <= x <= length_x_m and 0.0 <= y <= length_y_m):
        return 0.0, 0.0, 0.0
    largest = -math.inf
    for i in range(len(weights)):
        if weights[i] < FAR_FIELD_MIN_WEIGHT:
            continue
        dx, dy = x - means[i, 0], y - means[i, 1]
        exponent = math.log(weights[i] * scales[i]) - 0.5 * (
            dx * (precisions[i, 0, 0] * dx + precisions[i, 0, 1] * dy)
            + dy * (precisions[i, 1, 0] * dx + precisions[i, 1, 1] * dy))
        largest = max(largest, exponent)
    total = gradient_x = gradient_y = 0.0
    for i in range(len(weights)):
        if weights[i] < FAR_FIELD_MIN_WEIGHT:
            continue
        dx, dy = x - means[i, 0], y - means[i, 1]
        slope_x = precisions[i, 0, 0] * dx + precisions[i, 0, 1] * dy
        slope_y = precisions[i, 1, 0] * dx + precisions[i, 1, 1] * dy
        share = math.exp(math.log(weights[i] * scales[i]) - 0.5 * (dx * slope_x + dy * slope_y)
                         - largest)
        total += share
        gradient_x -= share * slope_x
        gradient_y -= share * slope_y
    return 1.0, gradient_x / total, gradient_y / total


@njit(cache=True)
def _attraction_at(x: float, y: float, previous: np.ndarray, weight: float, area_m2: float,
                   means: np.ndarray, precisions: np.ndarray, scales: np.ndarray,
                   weights: np.ndarray, length_x_m: float, length_y_m: float,
                   fov_radius_m: float, smoothing_m: float, hard: bool, mode: int,
                   pull: float, goal_x: float, goal_y: float,
                   arrival_m: float) -> tuple[float, float, float]:
    """The weighted attraction at (x, y) and its gradient [1/m]; 0 without components or weight.

    Eqs. 13-15: -w_f A f*(x) L(x), gradient -w_f A (L grad f* + f* grad L). Then the far field
    of the mode, w_f times a pull of `pull` per km:
    * LOG_DENSITY: along grad log pi = grad log f* + grad log L, blended in as eq. 15 weakens
      (all of it where |grad eq. 15| = 0, none where it reaches the pull), none inside a
      cut-out (pi = 0);
    * GOALS (goal_x finite): towards the goal, the conic potential w_f pull d / 1 km (quadratic
      inside arrival_m), whatever L.
    """
    if weight == 0.0 or len(weights) == 0:
        return 0.0, 0.0, 0.0
    likelihood, likelihood_x, likelihood_y = _likelihood_at(x, y, previous, fov_radius_m,
                                                            smoothing_m, hard)
    value = gradient_x = gradient_y = 0.0
    if likelihood > 0.0:
        density, density_x, density_y = density_and_gradient_at(
            x, y, means, precisions, scales, weights, length_x_m, length_y_m)
        scale = -weight * area_m2
        value = scale * density * likelihood
        gradient_x = scale * (likelihood * density_x + density * likelihood_x)
        gradient_y = scale * (likelihood * density_y + density * likelihood_y)
    strength = weight * pull / LENGTH_SCALE_M
    if mode == LOG_DENSITY and likelihood > 0.0:
        share = 1.0 - math.hypot(gradient_x, gradient_y) / strength
        inside, slope_x, slope_y = _log_density_slope(x, y, means, precisions, scales, weights,
                                                      length_x_m, length_y_m)
        slope_x += likelihood_x / likelihood
        slope_y += likelihood_y / likelihood
        norm = math.hypot(slope_x, slope_y)
        if share > 0.0 and inside > 0.0 and norm > 0.0:
            gradient_x -= share * strength * slope_x / norm
            gradient_y -= share * strength * slope_y / norm
    elif mode == GOALS and math.isfinite(goal_x):
        offset_x, offset_y = x - goal_x, y - goal_y
        distance = math.hypot(offset_x, offset_y)
        if distance >= arrival_m:
            value += strength * distance
            gradient_x += strength * offset_x / distance
            gradient_y += strength * offset_y / distance
        else:
            value += strength * 0.5 * (distance * distance / arrival_m + arrival_m)
            gradient_x += strength * offset_x / arrival_m
            gradient_y += strength * offset_y / arrival_m
    return value, gradient_x, gradient_y


@njit(cache=True)
def _obstacle_at(x: float, y: float, starts: np.ndarray, edges: np.ndarray,
                 lengths2: np.ndarray, normals: np.ndarray, bounds: np.ndarray,
                 centres: np.ndarray, radii: np.ndarray, length_x_m: float, length_y_m: float,
                 gain: float, influence_m: float,
                 auv_radius_m: float) -> tuple[float, float, float]:
    """Eqs. 16-17 at (x, y) summed over the C-obstacles and ROI walls within rho_0, and the
    gradient [1/m]; rho to a C-obstacle is the signed polygon distance minus the AUV radius."""
    value = gradient_x = gradient_y = 0.0
    distances, directions = polygon_distances_within(
        x, y, influence_m + auv_radius_m, starts, edges, lengths2, normals, bounds, centres,
        radii)
    for polygon in range(len(distances)):
        term, slope = repulsive_potential(distances[polygon] - auv_radius_m, gain, influence_m)
        value += term
        gradient_x += slope * directions[polygon, 0]
        gradient_y += slope * directions[polygon, 1]
    for distance, direction_x, direction_y in ((x, 1.0, 0.0), (length_x_m - x, -1.0, 0.0),
                                               (y, 0.0, 1.0), (length_y_m - y, 0.0, -1.0)):
        if distance <= influence_m:
            term, slope = repulsive_potential(distance, gain, influence_m)
            value += term
            gradient_x += slope * direction_x
            gradient_y += slope * direction_y
    return value, gradient_x, gradient_y


@njit(cache=True)
def _repulsion_at(x: float, y: float, peers: np.ndarray, gain: float,
                  influence_m: float) -> tuple[float, float, float]:
    """Eqs. 18-19 at (x, y) summed over the peers (k, 2) within rho_0, and the gradient [1/m]."""
    value = gradient_x = gradient_y = 0.0
    for peer in range(peers.shape[0]):
        offset_x = x - peers[peer, 0]
        offset_y = y - peers[peer, 1]
        squared = offset_x * offset_x + offset_y * offset_y
        if squared > influence_m * influence_m:
            continue
        distance = math.sqrt(squared)
        term, slope = repulsive_potential(distance, gain, influence_m)
        scale = slope / max(distance, RHO_FLOOR_M)
        value += term
        gradient_x += scale * offset_x
        gradient_y += scale * offset_y
    return value, gradient_x, gradient_y


class PeerIndex:
    """Positions of the other AUVs at one step, for radius queries.

    The compiled terms scan every peer and skip those out of reach, which costs less than a
    k-d tree that each planner would build for its own query of each step (docs/performance.md,
    benchmarks/bench_scale.py).
    """

    def __init__(self, positions_m: np.ndarray) -> None:
        """Hold (N, 2) peer positions [m] (the AUV itself excluded)."""
        self.positions_m = np.ascontiguousarray(positions_m, dtype=float).reshape(-1, 2)

    @classmethod
    def of_rows(cls, positions_m: np.ndarray) -> PeerIndex:
        """A PeerIndex holding positions_m as it is: (N, 2) float64, C-contiguous, as a fleet
        view's peers are (two a planner and step, without the conversion's checks)."""
        index = cls.__new__(cls)
        index.positions_m = positions_m
        return index

    def around(self, point: np.ndarray, radius_m: float) -> np.ndarray:
        """Positions (k, 2) [m] of a superset of the peers within radius_m of point: all of
        them (the terms skip those farther)."""
        return self.positions_m


class PotentialTerms(NamedTuple):
    """Values and gradients [1/m] of the terms of eq. 21 at one AUV position (a named tuple:
    the planners build one per step)."""

    attraction: float              # w_f U_att = -w_f pi~ (eqs. 13-15)
    obstacle: float                # U_obs, obstacles and ROI walls (eqs. 16-17)
    repulsion: float               # sum of U_rep over peers (eqs. 18-19)
    attraction_gradient: np.ndarray
    obstacle_gradient: np.ndarray
    repulsion_gradient: np.ndarray
    flow_gradient: np.ndarray      # grad (w_E phi~) = -w_E v / (V r)
    gradient: np.ndarray           # grad U of eq. 21: the sum of the four
    heading_rad: float | None      # eq. 22: direction of -grad U (ENU), None if it vanishes


class PotentialField:
    """Eq. 21 for one AUV: the current goal-PDF snapshot and obstacle map, precomputed."""

    def __init__(self, params: PlannerParams, roi: Roi) -> None:
        """Start with no PDF snapshot (no attraction) and no known obstacle."""
        self.params = params
        self.roi = roi
        self.area_m2 = roi.length_x_m * roi.length_y_m
        self.mixture: GaussianMixture | None = None
        self.obstacles = ConvexPolygons([])
        self._cutout_reach_m = params.fov_radius_m + (
            params.cutout_smoothing_m if params.cutout == 'smooth' else 0.0)
        self._mode = ATTRACTION_MODES.index(params.attraction)
        self.goal = (math.nan, math.nan)   # GOALS: the AUV's goal [m], NaN for none yet
        self._terms_inputs: tuple = (None, None, None, ())  # mixture, obstacles, goal, inputs

    def set_mixture(self, mixture: GaussianMixture | None) -> None:
        """Use this snapshot f*(., t_k) from now on."""
        self.mixture = mixture

    def set_obstacles(self, polygons: Sequence[np.ndarray]) -> None:
        """Use these obstacles B(t_k) (convex CCW polygons [m]); ValueError if one is bad."""
        self.obstacles = ConvexPolygons(polygons)

    def set_goal(self, goal_m: np.ndarray | None) -> None:
        """GOALS: head for this point [m] (None: no goal, eq. 15 alone)."""
        self.goal = ((math.nan, math.nan) if goal_m is None
                     else (float(goal_m[0]), float(goal_m[1])))

    def _mixture_arrays(self) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """w_f and the snapshot's means, precisions, scales and weights (none: no attraction)."""
        mixture = _NO_MIXTURE if self.mixture is None else self.mixture
        return (self.params.attraction_weight, mixture.means, mixture.precisions,
                mixture.scales, mixture.weights)

    def _cutout(self) -> tuple[float, float, bool]:
        """r, the smooth ramp width and whether the cut-out is the paper's hard one."""
        params = self.params
        return params.fov_radius_m, params.cutout_smoothing_m, params.cutout == 'hard'

    def _far_field(self) -> tuple[int, float, float, float, float]:
        """The attraction mode, its pull, the goal and the arrival distance _attraction_at
        takes."""
        return (self._mode, self.params.far_field_pull, self.goal[0], self.goal[1],
                self.params.goals.arrival_m)

    def _obstacle_arrays(self) -> tuple:
        """The stacked C-obstacle edges and the wall geometry _obstacle_at takes."""
        shapes, params = self.obstacles, self.params
        return (shapes.starts, shapes.edges, shapes.lengths2, shapes.normals, shapes.bounds,
                shapes.centres, shapes.radii, self.roi.length_x_m, self.roi.length_y_m,
                params.repulsion_gain, params.obstacle_influence_m, params.auv_radius_m)

    def likelihood(self, point: np.ndarray,
                   previous_peers: PeerIndex) -> tuple[float, np.ndarray]:
        """Eq. 14: L[x | X(t_(k-1))] over the other AUVs' FOV disks, and grad L [1/m]."""
        x, y = float(point[0]), float(point[1])
        value, gradient_x, gradient_y = _likelihood_at(
            x, y, previous_peers.around(point, self._cutout_reach_m), *self._cutout())
        return value, np.array([gradient_x, gradient_y])

    def attraction(self, point: np.ndarray,
                   previous_peers: PeerIndex) -> tuple[float, np.ndarray]:
        """Eqs. 13-15 weighted, w_f U_att = -w_f A f*(x) L(x), with the mode's far field, and
        the gradient [1/m] (the log-density far field has no closed-form value: eq. 15's)."""
        weight, means, precisions, scales, weights = self._mixture_arrays()
        value, gradient_x, gradient_y = _attraction_at(
            float(point[0]), float(point[1]), previous_peers.around(point, self._cutout_reach_m),
            weight, self.area_m2, means, precisions, scales, weights, self.roi.length_x_m,
            self.roi.length_y_m, *self._cutout(), *self._far_field())
        return value, np.array([gradient_x, gradient_y])

    def obstacle(self, point: np.ndarray) -> tuple[float, np.ndarray]:
        """Eqs. 16-17 summed over C-obstacles and ROI walls within rho_0, and gradient [1/m]."""
        value, gradient_x, gradient_y = _obstacle_at(float(point[0]), float(point[1]),
                                                     *self._obstacle_arrays())
        return value, np.array([gradient_x, gradient_y])

    def repulsion(self, point: np.ndarray, peers: PeerIndex) -> tuple[float, np.ndarray]:
        """Eqs. 18-19 summed over the peers within rho_0 at t_k, and gradient [1/m]."""
        influence = self.params.auv_influence_m
        value, gradient_x, gradient_y = _repulsion_at(
            float(point[0]), float(point[1]), peers.around(point, influence),
            self.params.repulsion_gain, influence)
        return value, np.array([gradient_x, gradient_y])

    def flow_gradient(self, current_mps: Current) -> np.ndarray:
        """grad (w_E phi~) = -w_E v / (V r) [1/m], since v = -grad phi and phi~ = phi / (V r)."""
        return (-self.params.energy_weight / (self.params.speed_mps * self.params.fov_radius_m)
                * np.asarray(current_mps, dtype=float))

    def static_values(self, points: np.ndarray) -> np.ndarray:
        """w_f U_att + U_obs at many points (P, 2) [m]: eq. 21 without the moving terms.

        The peers (cut-outs, eq. 18) and the current are left out; this is the landscape the
        local-minimum filling floods (core.planning.local_minima). U_att is -A f* (eq. 15),
        plus the far field: for GOALS its conic pull to the goal; for LOG_DENSITY the pull
        times -log f* (per km), which has the basins and saddles of -f* (a monotone map of it)
        without its underflow far from the modes.
        """
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        values = np.array([self.obstacle(point)[0] for point in points])
        weight = self.params.attraction_weight
        if self.mixture is None or weight == 0.0:
            return values
        density = self.mixture.density(points)
        values -= weight * self.area_m2 * density
        pull = weight * self.params.far_field_pull
        if self._mode == LOG_DENSITY:
            floor = np.finfo(float).tiny
            values -= pull * np.log(np.maximum(density, floor) / max(density.max(), floor))
        elif self._mode == GOALS and math.isfinite(self.goal[0]):
            distance = np.hypot(points[:, 0] - self.goal[0], points[:, 1] - self.goal[1])
            arrival = self.params.goals.arrival_m
            values += pull / LENGTH_SCALE_M * np.where(
                distance >= arrival, distance, 0.5 * (distance * distance / arrival + arrival))
        return values

    def on_station(self, point: np.ndarray, tolerance: float) -> bool:
        """Whether an AUV at point is where the attraction wants it, so that an equilibrium
        there is not a trap: near a mode of f* (|grad log f*| r < tolerance), or for GOALS
        within tolerance r of its goal."""
        radius = self.params.fov_radius_m
        if self._mode == GOALS and math.isfinite(self.goal[0]):
            return math.dist(point, self.goal) < tolerance * radius
        if self.mixture is None:
            return False
        density, gradient = self.mixture.density_and_gradient(np.asarray(point, dtype=float))
        density = float(density)
        return density > 0.0 and float(np.linalg.norm(gradient)) / density * radius < tolerance

    def evaluate(self, point: np.ndarray, *, peers: PeerIndex, previous_peers: PeerIndex,
                 current_mps: Current) -> PotentialTerms:
        """All terms of eq. 21 at point [m], in one call of the compiled terms.

        Args:
            point: (2,) AUV position x_j(t_k) [m].
            peers: the other AUVs at t_k (eq. 19).
            previous_peers: the other AUVs at t_(k-1) (cut-outs of eq. 14).
            current_mps: current velocity v(x_j, t_k) (u, v) [m/s] (eq. 20), a (2,) array or
                a pair (a planner's current window answers with a pair).
        """
        point = np.asarray(point, dtype=float)
        mixture, obstacles, goal, inputs = self._terms_inputs
        if mixture is not self.mixture or obstacles is not self.obstacles or goal != self.goal:
            params = self.params
            inputs = (-params.energy_weight / (params.speed_mps * params.fov_radius_m),
                      *self._mixture_arrays(), self.area_m2, *self._cutout(),
                      *self._far_field(), *self._obstacle_arrays(), params.auv_influence_m)
            self._terms_inputs = (self.mixture, self.obstacles, self.goal, inputs)
        gradients = np.empty((5, 2))
        attraction, obstacle, repulsion, gradient_x, gradient_y = _terms_at(
            point[0], point[1], previous_peers.around(point, self._cutout_reach_m),
            peers.around(point, self.params.auv_influence_m), float(current_mps[0]),
            float(current_mps[1]), gradients, *inputs)
        heading = (math.atan2(-gradient_y, -gradient_x) if gradient_x or gradient_y
                   else None)
        return PotentialTerms(attraction, obstacle, repulsion, gradients[0], gradients[1],
                              gradients[2], gradients[3], gradients[4], heading)


@njit(cache=True)
def _terms_at(x: float, y: float, previous: np.ndarray, peers: np.ndarray, current_x: float,
              current_y: float, gradients: np.ndarray, flow_scale: float, weight: float,
              means: np.ndarray, precisions: np.ndarray, scales: np.ndarray,
              weights: np.ndarray, area_m2: float,
              fov_radius_m: float, smoothing_m: float, hard: bool, mode: int, pull: float,
              goal_x: float, goal_y: float, arrival_m: float, starts: np.ndarray,
              edges: np.ndarray, lengths2: np.ndarray, normals: np.ndarray, bounds: np.ndarray,
              centres: np.ndarray, radii: np.ndarray, length_x_m: float, length_y_m: float,
              gain: float, obstacle_influence_m: float, auv_radius_m: float,
              auv_influence_m: float) -> tuple:
    """PotentialField.evaluate's terms in one compiled call: the attraction, obstacle and
    repulsion values and the total gradient (x, y) returned; the rows of gradients (5, 2)
    filled with the attraction, obstacle, repulsion and flow gradients (flow_scale times the
    current) and their sum, added in that order as PotentialField's term-by-term methods
    would."""
    attraction, attraction_x, attraction_y = _attraction_at(
        x, y, previous, weight, area_m2, means, precisions, scales, weights, length_x_m,
        length_y_m, fov_radius_m, smoothing_m, hard, mode, pull, goal_x, goal_y, arrival_m)
    obstacle, obstacle_x, obstacle_y = _obstacle_at(
        x, y, starts, edges, lengths2, normals, bounds, centres, radii, length_x_m, length_y_m,
        gain, obstacle_influence_m, auv_radius_m)
    repulsion, repulsion_x, repulsion_y = _repulsion_at(x, y, peers, gain, auv_influence_m)
    gradients[0, 0], gradients[0, 1] = attraction_x, attraction_y
    gradients[1, 0], gradients[1, 1] = obstacle_x, obstacle_y
    gradients[2, 0], gradients[2, 1] = repulsion_x, repulsion_y
    gradients[3, 0], gradients[3, 1] = flow_scale * current_x, flow_scale * current_y
    for axis in range(2):
        gradients[4, axis] = (gradients[0, axis] + gradients[1, axis] + gradients[2, axis]
                              + gradients[3, axis])
    return attraction, obstacle, repulsion, gradients[4, 0], gradients[4, 1]


def compile_kernels() -> None:
    """Compile the potential's numba kernels, or load them from numba's cache (next to the
    sources); core.planner.compile_kernels calls this."""
    roi = Roi(length_x_m=10000.0, length_y_m=10000.0)
    field = PotentialField(PlannerParams(
        attraction_weight=1.0, energy_weight=1.0, repulsion_gain=1.0, auv_influence_m=1000.0,
        obstacle_influence_m=1000.0, auv_radius_m=1.0, fov_radius_m=100.0, speed_mps=1.0), roi)
    field.set_mixture(GaussianMixture(means=[[5000.0, 5000.0]], covariances=[np.eye(2) * 1e6],
                                      weights=[1.0], roi=roi))
    field.set_obstacles([np.array([[1000.0, 1000.0], [2000.0, 1000.0], [2000.0, 2000.0]])])
    point, peers = np.array([1500.0, 1200.0]), PeerIndex(np.array([[1600.0, 1300.0]]))
    field.evaluate(point, peers=peers, previous_peers=peers, current_mps=np.zeros(2))
    field.attraction(point, peers)
    field.likelihood(point, peers)
    field.obstacle(point)
    field.repulsion(point, peers)
    field.obstacles.signed_distances(point)
    field.mixture.density_and_gradient(point)
