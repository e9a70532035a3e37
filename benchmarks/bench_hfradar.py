"""HF-radar totals as published: load and train time for a set of hourly files against the same
hours as one aggregated file (in alternation), whether both give the same field to the bit, and
the eq.-20 network's RMS error over the measured cells of W at each data time.

    python benchmarks/bench_hfradar.py --hourly DIR_OR_GLOB --aggregated FILE [--repeats 3]
"""
from __future__ import annotations

import argparse
import copy
import statistics
import time
from pathlib import Path

import numpy as np

from pdf_planner.core.ocean.network import TrainbrOptions, train_trainbr, training_set
from pdf_planner.core.ocean.source import ocean_from_scenario
from pdf_planner.core.scenario import default_scenario_path, load_scenario, scenario_from_mapping


def scenario_on(path: str, base: dict):
    """The paper's scenario with its current from the HF-radar totals at path."""
    raw = copy.deepcopy(base)
    raw['current']['source'] = 'hfradar'
    raw['current']['hfradar']['path'] = path
    return scenario_from_mapping(raw)


def load_and_train(scenario) -> tuple[float, float, object, object]:
    """Seconds to load the ocean and to train eq. 20 on it, with both."""
    started = time.perf_counter()
    ocean = ocean_from_scenario(scenario)
    loaded = time.perf_counter()
    settings = scenario.settings.current
    inputs, targets = training_set(scenario, ocean, settings)
    model, _ = train_trainbr(inputs, targets, hidden_units=settings.hidden_units,
                             options=TrainbrOptions(max_epochs=settings.max_epochs),
                             seed=settings.init_seed, data_source=ocean.describe())
    return loaded - started, time.perf_counter() - loaded, ocean, model


def main() -> None:
    """Alternate the two forms of the data; print medians, ratios and the fit."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--hourly', required=True, help='directory or glob of hourly files')
    parser.add_argument('--aggregated', required=True, help='one file of the same hours')
    parser.add_argument('--repeats', type=int, default=3)
    arguments = parser.parse_args()
    base = load_scenario(default_scenario_path()).raw
    forms = {'hourly': scenario_on(str(Path(arguments.hourly).expanduser()), base),
             'aggregated': scenario_on(str(Path(arguments.aggregated).expanduser()), base)}
    times: dict[str, dict[str, list[float]]] = {
        name: {'load': [], 'train': []} for name in forms}
    results = {}
    for repeat in range(arguments.repeats):
        for name, scenario in forms.items():
            load_s, train_s, ocean, model = load_and_train(scenario)
            times[name]['load'].append(load_s)
            times[name]['train'].append(train_s)
            results[name] = (ocean, model)
            print(f'repeat {repeat + 1} {name:>10}: load {load_s:6.3f} s, train {train_s:6.2f} s',
                  flush=True)
    for phase in ('load', 'train'):
        hourly = statistics.median(times['hourly'][phase])
        aggregated = statistics.median(times['aggregated'][phase])
        print(f'{phase:>5}: hourly median {hourly:.3f} s, aggregated median {aggregated:.3f} s, '
              f'hourly / aggregated {hourly / aggregated:.2f}')
    (hourly_ocean, hourly_model), (aggregated_ocean, aggregated_model) = (
        results['hourly'], results['aggregated'])
    roi = forms['hourly'].roi
    points = np.stack(np.meshgrid(np.linspace(0.0, roi.length_x_m, 46),
                                  np.linspace(0.0, roi.length_y_m, 42)), axis=-1).reshape(-1, 2)
    same = (np.array_equal(hourly_ocean.t_s, aggregated_ocean.t_s)
            and np.array_equal(hourly_ocean.valid, aggregated_ocean.valid)
            and all(np.array_equal(hourly_ocean.velocity(points, time_s),
                                   aggregated_ocean.velocity(points, time_s))
                    for time_s in np.linspace(0.0, hourly_ocean.t_s[-1], 25))
            and hourly_model.model_id == aggregated_model.model_id)
    print(f'same field and the same trained network to the bit: {same}')
    print(f'data: {hourly_ocean.describe()}')
    scenario = forms['hourly']
    errors = hourly_ocean.fit_error_by_time(hourly_model.predict, roi,
                                            (scenario.time.start_s, scenario.time.end_s))
    for time_s, rms, cells in errors:
        print(f'  t = {time_s / 3600.0:5.2f} h: RMS error {rms:.4f} m/s over {cells} measured '
              'cells of W')
    print(f'RMS over the hours: mean {np.mean([entry[1] for entry in errors]):.4f} m/s, max '
          f'{max(entry[1] for entry in errors):.4f} m/s')


if __name__ == '__main__':
    main()
