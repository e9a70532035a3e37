"""The simulated world of a mission: AUVs in the true ocean, sensing, collisions, statistics."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from pdf_planner.core.vehicle.deployment import Deployment
from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.ocean.field import OceanField
from pdf_planner.core.ocean.source import ocean_from_scenario
from pdf_planner.core.scenario import Scenario, default_scenario_path, load_scenario
from pdf_planner.core.vehicle.sensing import (BOUNDARY, OBSTACLE, CollisionEvent, CollisionMonitor,
                                              ObstacleSensor, scenario_polygons)
from pdf_planner.core.vehicle.dynamics import FleetDynamics, VehicleParameters


@dataclass(frozen=True)
class StepResult:
    """What one integration step produced: obstacles newly sensed, collision onsets."""

    detections: list[tuple[int, int]]   # (obstacle index, AUV index)
    collisions: list[CollisionEvent]


class MissionSetup:
    """The ground truth of a run: the AUVs (eq. 1) in the true current, obstacles, sensing."""

    def __init__(self, *, scenario: Scenario, dynamics: FleetDynamics, ocean: OceanField,
                 sensor: ObstacleSensor, monitor: CollisionMonitor, speed_mps: float,
                 obstacle_polygons: list[np.ndarray]) -> None:
        self.scenario = scenario
        self.dynamics = dynamics
        self.ocean = ocean
        self.sensor = sensor
        self.monitor = monitor
        self.speed_mps = speed_mps
        self.obstacle_polygons = obstacle_polygons
        self.auv_count = dynamics.count
        self.start_s = scenario.time.start_s
        self.active = np.ones(self.auv_count, dtype=bool)

    @classmethod
    def from_scenario(cls, scenario: Scenario, *,
                      goal_pdf: GaussianMixture | None = None) -> MissionSetup:
        """Build from the fleet, vehicle, obstacles and current sections (errors name fields).

        Args:
            scenario: the mission.
            goal_pdf: f*(x, t_0), which a sampled deployment (core.deployment) draws from.
        """
        positions = Deployment.from_scenario(scenario).positions(goal_pdf)
        speed = scenario.settings.fleet.speed_mps
        centre = np.array([scenario.roi.length_x_m, scenario.roi.length_y_m]) / 2.0
        towards_centre = np.arctan2(centre[1] - positions[:, 1], centre[0] - positions[:, 0])
        dynamics = FleetDynamics(params=VehicleParameters.from_scenario(scenario),
                                 positions_m=positions, headings_rad=towards_centre,
                                 energy_weight=1.0)
        return cls(scenario=scenario, dynamics=dynamics, ocean=ocean_from_scenario(scenario),
                   sensor=ObstacleSensor.from_scenario(scenario),
                   monitor=CollisionMonitor.from_scenario(scenario), speed_mps=speed,
                   obstacle_polygons=scenario_polygons(scenario))

    def integrate(self, *, course_cmd_rad: np.ndarray, speed_cmd_mps: np.ndarray,
                  time_s: float, dt_s: float) -> StepResult:
        """Advance every active AUV by dt_s in the current at time_s, then sense and check.

        An AUV that hits an obstacle or leaves W stops (inactive); AUV-AUV contacts are
        reported and both go on.
        """
        current = self.ocean.velocity(self.dynamics.positions_m, time_s)
        self.dynamics.step(course_cmd_rad=course_cmd_rad, speed_cmd_mps=speed_cmd_mps,
                           current_mps=current, dt_s=dt_s, active=self.active)
        positions = self.dynamics.positions_m
        detections = self.sensor.update(positions)
        collisions = self.monitor.check(positions, self.active)
        for event in collisions:
            if event.kind in (OBSTACLE, BOUNDARY):
                self.active[event.auv] = False
        return StepResult(detections=detections, collisions=collisions)


@njit(cache=True)
def fold_nearest_separations(positions_m: np.ndarray, minima_m: np.ndarray) -> None:
    """minima_m[i] = min(minima_m[i], distance from AUV i to its nearest other AUV) [m].

    One compiled pass over the pairs, squared distances compared, one square root per AUV:
    no (n, n, 2) temporaries for the simulator's every step."""
    count = positions_m.shape[0]
    for index in range(count):
        nearest = math.inf
        for other in range(count):
            if other != index:
                offset_x = positions_m[index, 0] - positions_m[other, 0]
                offset_y = positions_m[index, 1] - positions_m[other, 1]
                squared = offset_x * offset_x + offset_y * offset_y
                if squared < nearest:
                    nearest = squared
        minima_m[index] = min(minima_m[index], math.sqrt(nearest))


def compile_kernels() -> None:
    """Compile the simulator's numba kernels (vehicles, sensing, separations) or load them from
    numba's cache, by one step of the packaged scenario's fleet: scripts/setup.sh calls this,
    and the simulator before its first step, so that no step of the lockstep waits for it."""
    setup = MissionSetup.from_scenario(load_scenario(default_scenario_path()))
    stopped = np.zeros(setup.auv_count)
    setup.integrate(course_cmd_rad=stopped, speed_cmd_mps=stopped, time_s=setup.start_s,
                    dt_s=1.0)
    fold_nearest_separations(setup.dynamics.positions_m, np.full(setup.auv_count, math.inf))


class MissionStatistics:
    """Running minima of separations and the collision log of a run, for summary.json."""

    def __init__(self, *, auv_count: int) -> None:
        self.min_auv_separation_m = np.full(auv_count, math.inf)
        self.collisions: list[dict[str, object]] = []

    def update(self, setup: MissionSetup) -> None:
        """Fold the current positions into the AUV-AUV separation minima."""
        if setup.auv_count > 1:
            fold_nearest_separations(np.ascontiguousarray(setup.dynamics.positions_m),
                                     self.min_auv_separation_m)

    def record_collision(self, event: CollisionEvent, time_s: float) -> None:
        """Log one collision onset."""
        self.collisions.append({'time_s': time_s, 'kind': event.kind, 'auv_id': event.auv,
                                'other_id': event.other, 'distance_m': event.distance_m})

    def summary(self, *, setup: MissionSetup, simulated_s: float, wall_s: float,
                stale: np.ndarray, unanswered_steps: np.ndarray) -> dict[str, object]:
        """The JSON-ready summary of the run."""
        energy = setup.dynamics.energy
        elapsed_s = simulated_s - setup.start_s
        return {
            'scenario': setup.scenario.name,
            'auv_count': setup.auv_count,
            'simulated_s': elapsed_s,
            'wall_s': wall_s,
            'real_time_factor': elapsed_s / wall_s if wall_s > 0 else math.inf,
            'energy_per_auv': [float(value) for value in energy],
            'energy_total': float(energy.sum()),
            'energy_definition': 'integral of |x_dot - v|^2 dt [m^2/s] (eq. 3 with w_E = 1)',
            'min_auv_separation_m': [float(value) for value in self.min_auv_separation_m],
            'collision_count': len(self.collisions),
            'collisions': self.collisions,
            'stale_planners_at_end': [int(index) for index in np.flatnonzero(stale)],
            'unanswered_steps': [int(count) for count in unanswered_steps],
            'active_at_end': [bool(value) for value in setup.active],
            'current_data_source': setup.ocean.data_source(),
        }
