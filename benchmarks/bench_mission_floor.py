"""The mission's floor: the same closed loop in one process, core modules called in a loop.

Prints the wall time of each stage, so the ROS system's overhead (scripts/run_mission.sh) can
be measured against it. Usage: python benchmarks/bench_mission_floor.py [--hours H] [--scenario F]
"""
from __future__ import annotations

import argparse
import cProfile
import pstats
import time

import numpy as np

from pdf_planner.core.detection.coverage import CoverageModel
from pdf_planner.core.ocean.network import TrainbrOptions, train_trainbr, training_set
from pdf_planner.core.planning import planner as planner_kernels
from pdf_planner.core.simulation import mission as mission_kernels
from pdf_planner.core.simulation.mission import MissionSetup
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.ocean.source import ocean_from_scenario
from pdf_planner.core.detection.optimizer import optimize_schedule
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings
from pdf_planner.core.planning.planner import AuvPlanner
from pdf_planner.core.planning.potential import PeerIndex
from pdf_planner.core.scenario import default_scenario_path, load_scenario, scenario_from_mapping

SNAPSHOT_PERIOD_S = 60.0
"""The mixture_optimizer node's default snapshot period."""


def closed_loop(setup: MissionSetup, planners: list[AuvPlanner], schedule: MixtureSchedule,
                model, *, steps: int, step_s: float, record_every: int = 0,
                trace: list | None = None, trace_from_step: int = 0
                ) -> tuple[list[tuple[float, np.ndarray, np.ndarray, np.ndarray]], int]:
    """Step the fleet `steps` times: plan every AUV, integrate, sense, as the nodes do.

    Returns (time, positions, active, energy) every record_every steps and at the end (none
    if record_every is 0), and the number of collision onsets. With a trace list, every step
    from trace_from_step on appends (time, headings, commanded courses, escaping, active), as
    a bag's FleetState and HeadingCommands of that step hold them.
    """
    collisions = 0
    record: list[tuple[float, np.ndarray, np.ndarray, np.ndarray]] = []
    positions = setup.dynamics.positions_m.copy()
    courses = np.zeros(setup.auv_count)
    speeds = np.full(setup.auv_count, setup.speed_mps)
    time_s = setup.start_s
    # each AUV's peers: the others in id order, as core.planning.fleet_view gives them
    others = np.array([[peer for peer in range(setup.auv_count) if peer != auv]
                       for auv in range(setup.auv_count)], dtype=int)
    previous_peers = [PeerIndex(row) for row in positions[others]]
    for step in range(steps):
        if record_every and step % record_every == 0:
            record.append((time_s, positions.copy(), setup.active.copy(),
                           setup.dynamics.energy.copy()))
        if step % int(SNAPSHOT_PERIOD_S / step_s) == 0:
            snapshot = schedule.at(time_s)
            for planner in planners:
                planner.field.set_mixture(snapshot)
        currents = model.predict(positions, time_s)
        steered = np.where(setup.active[:, None], positions, np.nan)
        steered.flags.writeable = False     # shared, read-only, as the nodes' fleet views
        escaping = np.zeros(setup.auv_count, dtype=bool)
        peers = [PeerIndex(row) for row in positions[others]]
        for auv, planner in enumerate(planners):
            decision = planner.step(positions[auv], time_s, peers=peers[auv],
                                    previous_peers=previous_peers[auv],
                                    current_mps=currents[auv], steered_by_id=steered)
            courses[auv] = decision.heading_rad
            escaping[auv] = decision.escaping
        if trace is not None and step >= trace_from_step:
            trace.append((time_s, setup.dynamics.headings_rad, courses.copy(), escaping,
                          setup.active.copy()))
        result = setup.integrate(course_cmd_rad=courses, speed_cmd_mps=speeds, time_s=time_s,
                                 dt_s=step_s)
        collisions += len(result.collisions)
        if result.detections:
            polygons = [setup.obstacle_polygons[i] for i in np.flatnonzero(setup.sensor.known)]
            for planner in planners:
                planner.set_obstacles(polygons)
        previous_peers = peers
        positions = setup.dynamics.positions_m.copy()
        time_s += step_s
    if record_every:
        record.append((time_s, positions.copy(), setup.active.copy(),
                       setup.dynamics.energy.copy()))
    return record, collisions


def main() -> None:
    """Run the floor and print where the time goes."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--scenario', default=str(default_scenario_path()))
    parser.add_argument('--hours', type=float, default=None)
    parser.add_argument('--profile', action='store_true', help='print the top functions')
    arguments = parser.parse_args()
    scenario = load_scenario(arguments.scenario)
    if arguments.hours is not None:
        raw = dict(scenario.raw)
        raw['time'] = {**raw['time'], 'end_s': scenario.time.start_s + arguments.hours * 3600}
        scenario = scenario_from_mapping(raw)

    began = time.perf_counter()
    schedule = MixtureSchedule.from_scenario(scenario)
    result = optimize_schedule(schedule, CoverageModel.from_scenario(scenario),
                               settings=OptimizerSettings.from_scenario(scenario),
                               rng=np.random.default_rng(scenario.seed))
    optimized_s = time.perf_counter() - began

    began = time.perf_counter()
    settings = scenario.settings.current
    inputs, targets = training_set(scenario, ocean_from_scenario(scenario), settings)
    model, _ = train_trainbr(inputs, targets, hidden_units=settings.hidden_units,
                             options=TrainbrOptions(max_epochs=settings.max_epochs),
                             seed=settings.init_seed, data_source='floor benchmark')
    trained_s = time.perf_counter() - began

    began = time.perf_counter()
    planner_kernels.compile_kernels()       # as the planner and simulator nodes before a step
    mission_kernels.compile_kernels()
    kernels_s = time.perf_counter() - began

    setup = MissionSetup.from_scenario(scenario)
    first = AuvPlanner.from_scenario(scenario, auv_id=0)     # its goals serve every planner
    planners = [first] + [AuvPlanner.from_scenario(scenario, auv_id=auv, goals=first.goals)
                          for auv in range(1, setup.auv_count)]
    steps = scenario.time.step_count
    profiler = cProfile.Profile() if arguments.profile else None
    began = time.perf_counter()
    if profiler:
        profiler.enable()
    closed_loop(setup, planners, result.schedule, model, steps=steps, step_s=scenario.time.step_s)
    if profiler:
        profiler.disable()
    loop_s = time.perf_counter() - began
    simulated_s = steps * scenario.time.step_s
    print(f'scenario {scenario.name}: {setup.auv_count} AUVs, {steps} steps')
    print(f'optimization           {optimized_s:8.2f} s')
    print(f'current-model training {trained_s:8.2f} s')
    print(f'kernel loading         {kernels_s:8.2f} s')
    print(f'closed loop            {loop_s:8.2f} s  ({1e6 * loop_s / steps:.0f} us/step, '
          f'real-time factor {simulated_s / loop_s:.0f})')
    print(f'total                  {optimized_s + trained_s + kernels_s + loop_s:8.2f} s')
    print(f'energy total           {setup.dynamics.energy.sum():.4g} m^2/s, '
          f'{int(setup.sensor.known.sum())} obstacles sensed')
    if profiler:
        pstats.Stats(profiler).sort_stats('cumulative').print_stats(15)


if __name__ == '__main__':
    main()
