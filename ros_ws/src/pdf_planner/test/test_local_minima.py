"""Tests of local-minimum detection and escape (filling and random walk) of the planner."""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from pdf_planner.core.geometry.polygons import ConvexPolygons
from pdf_planner.core.planning.local_minima import EscapeParams, flood_exit
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.planning.planner import AuvPlanner
from pdf_planner.core.planning.potential import PeerIndex, PlannerParams
from pdf_planner.core.scenario import Roi, ScenarioError
from pdf_planner.core.scenario.settings import build_section

ROI = Roi(length_x_m=90000.0, length_y_m=82510.0)
KM = 1000.0
NOBODY = PeerIndex(np.zeros((0, 2)))
STEP_S = 10.0           # coarse kinematic steps keep the tests fast: 20 m per step at 2 m/s


def rectangle(x0: float, x1: float, y0: float, y1: float) -> np.ndarray:
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]) * KM


def planner(escape: EscapeParams | None = None, *, seed: int = 7, **changes) -> AuvPlanner:
    params = PlannerParams(attraction_weight=1.0, energy_weight=1.0, repulsion_gain=200.0,
                           auv_influence_m=10000.0, obstacle_influence_m=5000.0,
                           auv_radius_m=50.0, fov_radius_m=5000.0, speed_mps=2.0)
    return AuvPlanner(dataclasses.replace(params, **changes), escape or EscapeParams(), ROI,
                      seed=seed, auv_id=0)


def single_mode(x_km: float, y_km: float, sigma_km: float = 5.0) -> GaussianMixture:
    return GaussianMixture(means=[[x_km * KM, y_km * KM]],
                           covariances=[np.eye(2) * (sigma_km * KM) ** 2], weights=[1.0],
                           roi=ROI)


def fly(auv: AuvPlanner, start_m, steps: int, *,
        current_mps=(0.0, 0.0)) -> tuple[np.ndarray, list[bool]]:
    """Kinematic point at 2 m/s over ground along the planner's heading (the current enters
    eq. 21 only); the track and escaping flags. The goals attraction has this one AUV."""
    point = np.asarray(start_m, dtype=float)
    track, flags = [point], []
    for step in range(steps):
        decision = auv.step(point, step * STEP_S, peers=NOBODY, previous_peers=NOBODY,
                            current_mps=np.asarray(current_mps, dtype=float),
                            steered_by_id=point[np.newaxis])
        point = point + 2.0 * STEP_S * np.array([math.cos(decision.heading_rad),
                                                 math.sin(decision.heading_rad)])
        track.append(point)
        flags.append(decision.escaping)
    return np.array(track), flags


POCKET = [rectangle(44, 46, 28, 52), rectangle(30, 44, 28, 30), rectangle(30, 44, 50, 52)]
"""A U opening west, 14 km deep and 20 km wide inside; the PDF mode lies east of its base."""


def in_pocket(point: np.ndarray) -> bool:
    return 30 * KM < point[0] < 44 * KM and 30 * KM < point[1] < 50 * KM


def test_auv_trapped_in_a_u_pocket_escapes_and_reaches_the_mode():
    auv = planner()
    auv.field.set_obstacles(POCKET)
    auv.field.set_mixture(single_mode(54.0, 40.0))
    track, flags = fly(auv, [25 * KM, 40.3 * KM], 4500)
    entered = next(i for i, p in enumerate(track) if in_pocket(p))
    left = next(i for i in range(entered, len(track)) if not in_pocket(track[i]))
    assert len(auv.escape.traps) >= 1 and in_pocket(auv.escape.traps[0])
    assert left - entered < 2000                          # bounded: out within 2000 steps
    assert any(flags)
    assert np.linalg.norm(track[-1] - auv.field.mixture.means[0]) < 3 * KM
    polygons = ConvexPolygons(POCKET)
    assert min(polygons.signed_distances(p)[0].min() for p in track) > 1 * KM


def test_without_escape_the_pocket_keeps_the_auv():
    never = EscapeParams(opposition_ratio=1e9)    # detection disabled
    auv = planner(never)
    auv.field.set_obstacles(POCKET)
    auv.field.set_mixture(single_mode(54.0, 40.0))
    track, flags = fly(auv, [25 * KM, 40.3 * KM], 4500)
    assert in_pocket(track[-1]) and not any(flags) and not auv.escape.traps


def test_auv_on_station_at_a_mode_next_to_an_obstacle_is_not_stuck():
    obstacle = [rectangle(58, 62, 38, 42)]                # mode 4 km west of its face
    for tolerance, expect_stuck in ((EscapeParams().station_tolerance, False), (1e-6, True)):
        auv = planner(EscapeParams(station_tolerance=tolerance))
        auv.field.set_obstacles(obstacle)
        auv.field.set_mixture(single_mode(54.0, 40.0))
        track, _ = fly(auv, [50 * KM, 40.2 * KM], 1500)
        assert bool(auv.escape.traps) == expect_stuck
        if not expect_stuck:
            assert np.linalg.norm(track[-500:] - [54 * KM, 40 * KM], axis=1).max() < 1.5 * KM


def test_auv_goes_around_a_convex_obstacle_in_front_of_the_mode():
    auv = planner()
    auv.field.set_obstacles([rectangle(43, 47, 38, 42)])
    auv.field.set_mixture(single_mode(60.0, 40.0, sigma_km=6.0))
    track, _ = fly(auv, [39 * KM, 40.3 * KM], 3000)
    assert auv.escape.traps
    assert np.linalg.norm(track[-1] - [60 * KM, 40 * KM]) < 3 * KM


def test_vanishing_gradient_random_walk_is_deterministic_under_the_seed():
    def headings(seed: int) -> list[float]:
        auv = planner(EscapeParams(kick_steps=5), seed=seed, energy_weight=0.0)
        point = np.array([45 * KM, 40 * KM])    # no PDF, obstacles or peers: grad U = 0
        return [auv.step(point, float(k), peers=NOBODY, previous_peers=NOBODY,
                         current_mps=np.zeros(2)).heading_rad for k in range(20)]

    first, again, other = headings(7), headings(7), headings(8)
    assert first == again
    assert first != other
    assert len(set(first)) == 4                  # a new random heading every 5 steps


def test_flood_exit_crosses_the_lowest_saddle():
    x = np.linspace(-3.0, 3.0, 61)
    line = (x * x - 4.0) ** 2 / 16.0 + 0.2 * x   # two wells, the one at x = -2 lower
    values = np.tile(line, (5, 1)) + np.linspace(0.0, 0.4, 5)[:, None]
    route = flood_exit(values, (4, 50), margin=1e-3)   # start high in the right-hand well
    assert route[0] == (4, 50)
    assert values[route[-1]] < values[0, 50]     # below the right well's floor
    assert x[route[-1][1]] < 0.0                 # in the left well
    assert flood_exit(np.add.outer(x * x, x * x), (30, 30), margin=1e-3) is None


def test_escape_section_is_validated():
    assert build_section(EscapeParams, None, 'planner.escape') == EscapeParams()
    assert build_section(EscapeParams, {'window_steps': 100},
                         'planner.escape').window_steps == 100
    with pytest.raises(ScenarioError, match='planner.escape.fill_cell_m: must be > 0'):
        build_section(EscapeParams, {'fill_cell_m': -1.0}, 'planner.escape')


WESTWARD_SHELF_CURRENT = (-0.27, -0.05)
"""The paper mission's current near its west wall, pushing the AUVs onto it."""


def test_paper_attraction_leaves_the_auv_at_the_west_wall():
    """The trap of the paper's mission: eq. 15 is ~1e-10 per m this far from the mode, the
    current's term ~1e-5, so the AUV rides onto the wall and stays there; and the escape
    cannot fire, since the wall pushes east, the same way as the (negligible) attraction."""
    auv = planner(attraction='paper')
    auv.field.set_mixture(single_mode(60.0, 45.0, sigma_km=6.0))
    track, flags = fly(auv, [9 * KM, 40 * KM], 3000, current_mps=WESTWARD_SHELF_CURRENT)
    assert track[-1000:, 0].max() < 8 * KM
    assert not auv.escape.traps and not any(flags)


@pytest.mark.parametrize('attraction', ['log_density', 'goals'])
def test_a_far_field_brings_the_auv_off_the_west_wall_to_the_mode(attraction):
    auv = planner(attraction=attraction, far_field_pull=2.0)
    auv.field.set_mixture(single_mode(60.0, 45.0, sigma_km=6.0))
    track, _ = fly(auv, [6 * KM, 40 * KM], 3000, current_mps=WESTWARD_SHELF_CURRENT)
    assert np.linalg.norm(track[-1] - [60 * KM, 45 * KM]) < 3 * KM


@pytest.mark.parametrize('attraction', ['log_density', 'goals'])
def test_a_far_field_trapped_in_a_u_pocket_escapes_by_filling(attraction):
    auv = planner(attraction=attraction, far_field_pull=2.0)
    auv.set_obstacles(POCKET)
    auv.field.set_mixture(single_mode(54.0, 40.0))
    track, flags = fly(auv, [25 * KM, 40.3 * KM], 4500)
    assert auv.escape.traps and in_pocket(auv.escape.traps[0]) and any(flags)
    entered = next(i for i, p in enumerate(track) if in_pocket(p))
    assert not in_pocket(track[entered + 2000])
    assert np.linalg.norm(track[-1] - [54 * KM, 40 * KM]) < 3 * KM
    polygons = ConvexPolygons(POCKET)
    assert min(polygons.signed_distances(p)[0].min() for p in track) > 1 * KM


def test_a_goal_reached_beside_an_obstacle_is_station_not_a_trap():
    auv = planner(attraction='goals', far_field_pull=2.0)
    auv.set_obstacles([rectangle(58, 62, 38, 42)])        # its west face 4 km east of the mode
    auv.field.set_mixture(single_mode(54.0, 40.0))
    track, _ = fly(auv, [40 * KM, 40.2 * KM], 2000)
    assert not auv.escape.traps
    assert np.linalg.norm(track[-500:] - [54 * KM, 40 * KM], axis=1).max() < 2.5 * KM
