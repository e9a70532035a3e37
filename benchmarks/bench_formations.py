"""Measured track detection of fixed formations of n sensors: what a fleet on station can reach.

The report's measure (pdf_planner.core.evaluation.metrics: Monte Carlo tracks from f_T, f_V,
f_theta and Delta T of the scenario, k detections by distinct sensors within r) for static
formations of the scenario's n sensors at the ROI's centre: one hexagonal cluster at several
spacings, and groups of k co-located sensors (tight triangles) spread apart. It bounds what any
goal PDF followed by a planner that keeps its AUVs a few km apart can give once on station.
Usage: python benchmarks/bench_formations.py [--tracks N]
"""
from __future__ import annotations

import argparse

import numpy as np

from pdf_planner.core.detection.coverage import parse_track_detection
from pdf_planner.core.evaluation.metrics import detection_counts, sample_tracks
from pdf_planner.core.scenario import default_scenario_path, load_scenario


def hexagonal(count: int, spacing_km: float) -> np.ndarray:
    """The count points of a hexagonal lattice of this spacing nearest its origin [km]."""
    rows = np.arange(-count, count + 1)
    lattice = np.array([(i * spacing_km + j * spacing_km / 2.0, j * spacing_km * np.sqrt(3) / 2)
                        for i in rows for j in rows])
    return lattice[np.argsort(np.hypot(*lattice.T), kind='stable')[:count]]


def groups(count: int, size: int, spacing_km: float, separation_km: float) -> np.ndarray:
    """count sensors as groups of size (hexagonal, this spacing) on a square grid of centres
    separation_km apart [km]."""
    group_count = -(-count // size)
    side = int(np.ceil(np.sqrt(group_count)))
    centres = [(separation_km * (a - (side - 1) / 2), separation_km * (b - (side - 1) / 2))
               for b in range(side) for a in range(side)][:group_count]
    points = np.vstack([hexagonal(size, spacing_km) + centre for centre in centres])
    return points[:count]


def main() -> None:
    """Print the detection of each formation."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--tracks', type=int, default=20000)
    arguments = parser.parse_args()
    scenario = load_scenario(default_scenario_path())
    track, settings = parse_track_detection(scenario)
    count, required = settings['sensor_count'], settings['required_detections']
    tracks = sample_tracks(track, roi=scenario.roi, start_times_s=[0.0],
                           tracks_per_time=arguments.tracks, rng=np.random.default_rng(1))
    times_s = np.array([0.0, track.duration_s])
    centre_km = np.array([scenario.roi.length_x_m, scenario.roi.length_y_m]) / 2000.0

    def detection(points_km: np.ndarray) -> float:
        positions = np.repeat((points_km + centre_km)[np.newaxis] * 1000.0, 2, axis=0)
        counts = detection_counts(tracks, times_s=times_s, positions_m=positions,
                                  radius_m=settings['radius_m'])
        return float(np.mean(counts >= required))

    error = 1.0 / np.sqrt(arguments.tracks)
    print(f'{count} sensors, k = {required}, r = {settings["radius_m"] / 1000:g} km, '
          f'{arguments.tracks} tracks (s.e. below {error / 2:.4f}), formations at the ROI centre')
    for spacing in (2.0, 3.5, 5.0, 6.0):
        value = detection(hexagonal(count, spacing))
        print(f'one hexagonal cluster, spacing {spacing:g} km: {value:.4f}')
    for size in (required, required + 1):
        for spacing in (0.2, 2.0, 3.5):
            points = groups(count, size, spacing, separation_km=25.0)
            print(f'groups of {size}, spacing {spacing:g} km, 25 km apart: '
                  f'{detection(points):.4f}')


if __name__ == '__main__':
    main()
