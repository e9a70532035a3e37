"""Benchmark of the mixture optimizer on the paper-like case: timings, P_t, gradient check, MC."""
from __future__ import annotations

import argparse
import time

import numpy as np

from pdf_planner.core.detection.coverage import CoverageModel, monte_carlo_track_detection
from pdf_planner.core.density.mixture import MixtureSchedule
from pdf_planner.core.detection.optimizer import optimize_schedule
from pdf_planner.core.detection.optimizer_settings import OptimizerSettings
from pdf_planner.core.scenario import default_scenario_path, load_scenario


def gradient_check(coverage: CoverageModel, phi: np.ndarray, weights: np.ndarray) -> float:
    """Max relative error of the analytic dP_t/dw against central finite differences."""
    _, analytic = coverage.probability_and_gradient(phi, weights)
    step = 1e-6
    numeric = np.array([(coverage.probability(phi, weights + step * unit)
                         - coverage.probability(phi, weights - step * unit)) / (2 * step)
                        for unit in np.eye(len(weights))])
    return float(np.max(np.abs(analytic - numeric)) / np.max(np.abs(numeric)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--repeats', type=int, default=3, help='timed optimization runs')
    parser.add_argument('--trials', type=int, default=1000000, help='Monte Carlo trials')
    options = parser.parse_args()
    scenario = load_scenario(default_scenario_path())
    schedule = MixtureSchedule.from_scenario(scenario)
    began = time.perf_counter()
    coverage = CoverageModel.from_scenario(scenario)
    setup_s = time.perf_counter() - began
    settings = OptimizerSettings.from_scenario(scenario)
    print(f'case: m = {schedule.component_count}, M = {schedule.collocation_count}, '
          f'n = {coverage.sensor_count}, k = {coverage.required_detections}, '
          f'r = {coverage.radius_m:g} m, {len(coverage.track.heading_weights)} headings x '
          f'{len(coverage.track.speed_weights)} speeds, grid {coverage.grid_cells}, '
          f'{len(coverage.start_points)} start points, FFT {coverage.fft_shape}, '
          f'{1 + int(schedule.collocation_count > 1) + settings.random_starts} starts per t_k')
    print(f'kernel set-up (once): {setup_s:.3f} s')

    snapshot = schedule.snapshot(float(schedule.times_s[0]), np.full(12, 1.0 / 12))
    phi_times = []
    for _ in range(3):
        began = time.perf_counter()
        phi = coverage.component_phi(snapshot)
        phi_times.append(time.perf_counter() - began)
    print(f'phi of all components at one t_k (FFT): {min(phi_times):.3f} s (best of 3)')

    runs, cpu = [], []
    for _ in range(options.repeats):
        began, began_cpu = time.perf_counter(), time.process_time()
        result = optimize_schedule(schedule, coverage, settings=settings,
                                   rng=np.random.default_rng(scenario.seed))
        runs.append(time.perf_counter() - began)
        cpu.append(time.process_time() - began_cpu)
    print(f'whole optimization (phi + SLSQP, {result.evaluations} evaluations): '
          f'best {min(runs):.2f} s, median {np.median(runs):.2f} s over {len(runs)} runs '
          f'(CPU time best {min(cpu):.2f} s; wall time grows with other load on the cores)')
    print(f'set-up + optimization: {setup_s + min(runs):.2f} s (target < 10 s)')

    print('t_k [h]  P_t uniform  P_t optimized  ratio  dominant weights')
    for index, time_s in enumerate(schedule.times_s):
        weights = result.schedule.weights[index]
        top = np.argsort(weights)[::-1][:3]
        described = ', '.join(f'w{i + 1}={weights[i]:.2f}' for i in top if weights[i] > 0.005)
        print(f'{time_s / 3600:6.1f}  {result.uniform_probability[index]:11.6f}  '
              f'{result.optimized_probability[index]:13.6f}  '
              f'{result.optimized_probability[index] / result.uniform_probability[index]:5.1f}'
              f'  {described}')
    below = np.sum(result.optimized_probability < result.uniform_probability)
    print(f'time-integrated P_t: uniform {result.uniform_time_integrated_probability:.6f}, '
          f'optimized {result.time_integrated_probability:.6f}; t_k below uniform: {below}')

    rng = np.random.default_rng(1)
    errors = [gradient_check(coverage, phi, point) for point in
              [np.full(12, 1.0 / 12), rng.dirichlet(np.ones(12)), rng.dirichlet(np.ones(12))]]
    print(f'gradient check (analytic vs central differences, 3 points): max relative error '
          f'{max(errors):.2e}')

    print('binomial (exact) vs Poisson (eq. 8) and Monte Carlo at n = 12, t_1:')
    best = result.schedule.weights[0]
    for label, weights in [('uniform', np.full(12, 1.0 / 12)), ('optimized', best)]:
        mixture = snapshot.with_weights(weights)
        exact = coverage.probability(phi, weights)
        poisson = coverage.probability(phi, weights, formula='poisson')
        began = time.perf_counter()
        estimate, error = monte_carlo_track_detection(
            mixture, track=coverage.track, radius_m=coverage.radius_m,
            sensor_count=coverage.sensor_count,
            required_detections=coverage.required_detections, trials=options.trials,
            rng=np.random.default_rng(3))
        print(f'  {label:9s}: binomial {exact:.6f}, Poisson {poisson:.6f} '
              f'({100 * (poisson - exact) / exact:+.1f} %), Monte Carlo {estimate:.6f} '
              f'+- {error:.6f} ({options.trials} trials, {time.perf_counter() - began:.1f} s; '
              f'binomial - MC = {(exact - estimate) / error:+.1f} sigma)')

    coupled_settings = OptimizerSettings(random_starts=settings.random_starts,
                                         max_weight_change_per_step=0.1)
    began = time.perf_counter()
    coupled = optimize_schedule(schedule, coverage, settings=coupled_settings,
                                rng=np.random.default_rng(scenario.seed))
    steps = np.max(np.abs(np.diff(coupled.schedule.weights, axis=0)))
    print(f'coupled (max change 0.1 per step): {time.perf_counter() - began:.2f} s '
          f'({coupled.evaluations} evaluations), '
          f'time-integrated P_t {coupled.time_integrated_probability:.6f}, '
          f'largest step {steps:.3f}')


if __name__ == '__main__':
    main()
