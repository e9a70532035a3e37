"""Benchmark the eq. 20 current model: trainbr time and accuracy, and the service round trip."""
from __future__ import annotations

import argparse
import array
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from pdf_planner.core.ocean.network import (TrainbrOptions, train_trainbr, training_cache_key,
                                            training_set)
from pdf_planner.core.ocean.source import ocean_from_scenario
from pdf_planner.core.scenario import default_scenario_path, load_scenario
from pdf_planner.nodes import topics
from pdf_planner.nodes.current_field import CurrentFieldNode
from pdf_planner_msgs.srv import CurrentVelocity

BATCHES = (1, 100, 1000, 10000)


def train(scenario, settings):
    """Train on the forecast grid; print time, fit and the Bayesian hyperparameters."""
    ocean = ocean_from_scenario(scenario)
    inputs, targets = training_set(scenario, ocean, settings)
    print(f'training set: {settings.training_grid[0]} x {settings.training_grid[1]} grid every '
          f'{settings.training_interval_s:g} s -> {len(inputs)} samples; s = '
          f'{settings.hidden_units}, P = {6 * settings.hidden_units + 2}')
    model, report = train_trainbr(inputs, targets, hidden_units=settings.hidden_units,
                                  options=TrainbrOptions(max_epochs=settings.max_epochs),
                                  seed=settings.init_seed, data_source=ocean.describe())
    rng = np.random.default_rng(12345)
    count = 20000
    points = rng.uniform([0.0, 0.0], [scenario.roi.length_x_m, scenario.roi.length_y_m],
                         size=(count, 2))
    times = rng.uniform(scenario.time.start_s, scenario.time.end_s, size=count)
    truth = ocean.velocity(points, times)
    error = np.linalg.norm(model.predict(points, times) - truth, axis=1)
    mean_speed = np.linalg.norm(truth, axis=1).mean()
    rmse = float(np.sqrt(np.mean(error ** 2)))
    print(f'training time: {report.seconds:.2f} s ({report.epochs} epochs, stop: '
          f'{report.stop_reason}, {1e3 * report.seconds / max(report.epochs, 1):.1f} ms/epoch)')
    print(f'trainbr: gamma = {report.gamma:.1f} of P = {report.parameter_count}, alpha = '
          f'{report.alpha:.4g}, beta = {report.beta:.4g}, final mu = {report.mu:.3g}')
    print(f'training RMSE: {report.training_rmse_mps:.5f} m/s')
    print(f'held-out RMSE ({count} random points in W x [t0, tf]): {rmse:.5f} m/s = '
          f'{100.0 * rmse / mean_speed:.2f} % of the mean speed {mean_speed:.3f} m/s '
          f'(max error {error.max():.4f} m/s)')
    return model


def _request(count: int, rng: np.random.Generator, scenario) -> CurrentVelocity.Request:
    request = CurrentVelocity.Request()
    request.x = array.array('d', rng.uniform(0.0, scenario.roi.length_x_m, count).tobytes())
    request.y = array.array('d', rng.uniform(0.0, scenario.roi.length_y_m, count).tobytes())
    request.t = array.array('d', rng.uniform(0.0, scenario.time.end_s, count).tobytes())
    return request


def serve(scenario_path: Path, scenario, model, repeats: int) -> None:
    """Round trips through the real service: server node spun in its own thread."""
    with tempfile.TemporaryDirectory() as cache_dir:
        model.save(Path(cache_dir) / f'current_{training_cache_key(scenario)}.npz')
        context = Context()
        rclpy.init(context=context)
        server = CurrentFieldNode(context=context, parameter_overrides=[
            Parameter('scenario', value=str(scenario_path)),
            Parameter('cache_dir', value=cache_dir)])
        assert server.model_id == model.model_id, 'the node did not load the cached model'
        server_executor = SingleThreadedExecutor(context=context)
        server_executor.add_node(server)
        thread = threading.Thread(target=server_executor.spin, daemon=True)
        thread.start()
        client_node = rclpy.create_node('bench_current_client', context=context)
        client = client_node.create_client(CurrentVelocity, topics.CURRENT_VELOCITY)
        client_executor = SingleThreadedExecutor(context=context)
        client_executor.add_node(client_node)
        try:
            if not client.wait_for_service(timeout_sec=10.0):
                raise RuntimeError('current_field service did not come up')
            rng = np.random.default_rng(0)
            for count in BATCHES:
                request = _request(count, rng, scenario)
                latencies = []
                for index in range(repeats + 3):
                    start = time.perf_counter()
                    future = client.call_async(request)
                    client_executor.spin_until_future_complete(future, timeout_sec=10.0)
                    elapsed = time.perf_counter() - start
                    response = future.result()
                    if response is None or not response.success or len(response.u) != count:
                        raise RuntimeError(f'bad response for a batch of {count}')
                    if index >= 3:          # warm-up calls excluded
                        latencies.append(elapsed)
                median = float(np.median(latencies))
                print(f'service round trip, batch {count:>5}: median {1e3 * median:7.2f} ms, '
                      f'p90 {1e3 * np.percentile(latencies, 90):7.2f} ms, '
                      f'{count / median:10.0f} points/s')
        finally:
            client_executor.shutdown()
            server_executor.shutdown()
            thread.join(timeout=5.0)
            client_node.destroy_node()
            server.destroy_node()
            rclpy.try_shutdown(context=context)


def time_ground_truth(scenario) -> None:
    """The simulator's per-step call: the true current at 12 AUV positions."""
    ocean = ocean_from_scenario(scenario)
    points = np.random.default_rng(0).uniform(0.0, 80000.0, size=(12, 2))
    calls = 2000
    best = min(_timed(lambda: ocean.velocity(points, 42.0), calls) for _ in range(3))
    print(f'ground-truth current at 12 points: {1e6 * best:.1f} us per call')


def _timed(call, calls: int) -> float:
    """Seconds per call of call() over `calls` calls."""
    start = time.perf_counter()
    for _ in range(calls):
        call()
    return (time.perf_counter() - start) / calls


def main() -> None:
    """Train on the scenario's forecast, then time the service."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument('--scenario', type=Path, default=default_scenario_path())
    parser.add_argument('--repeats', type=int, default=50, help='calls per batch size')
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    time_ground_truth(scenario)
    model = train(scenario, scenario.settings.current)
    serve(args.scenario, scenario, model, args.repeats)


if __name__ == '__main__':
    main()
