"""What the visualizer draws: statuses, tracks, the outline of W, f* as an occupancy grid."""
from __future__ import annotations

import numpy as np

from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.scenario import Roi
from pdf_planner.core.evaluation.scene import (ACTIVE, INACTIVE, STALE, TrackHistory, auv_status,
                                               closed, density_grid, outline_segments, roi_outline,
                                               segments)

ROI = Roi(length_x_m=10000.0, length_y_m=6000.0)


def test_status_outline_and_closed_polygons():
    assert auv_status([True, True, False, False], [False, True, False, True]).tolist() == [
        ACTIVE, STALE, INACTIVE, INACTIVE]
    np.testing.assert_array_equal(roi_outline(ROI)[[0, 2, 4]], [[0, 0], [10000, 6000], [0, 0]])
    triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    np.testing.assert_array_equal(closed(triangle), [[0, 0], [1, 0], [0, 1], [0, 0]])
    pairs = outline_segments([closed(triangle), roi_outline(ROI)])
    assert pairs.shape == (7, 2, 2)
    np.testing.assert_array_equal(pairs[2], [[0, 1], [0, 0]])
    assert outline_segments([]).shape == (0, 2, 2)


def test_tracks_become_the_segments_of_one_line_list():
    tracks = np.array([[[0.0, 0.0], [5.0, 5.0]], [[1.0, 0.0], [5.0, 6.0]],
                       [[2.0, 0.0], [5.0, 7.0]]])          # 3 points of 2 AUVs
    pairs = segments(tracks)
    assert pairs.shape == (4, 2, 2)
    np.testing.assert_array_equal(pairs[0], [[0, 0], [1, 0]])
    np.testing.assert_array_equal(pairs[1], [[5, 5], [5, 6]])
    assert segments(tracks[:1]).shape == (0, 2, 2)


def test_tracks_keep_the_last_seconds_and_start_over_when_time_goes_back():
    history = TrackHistory(keep_s=20.0)
    assert all(history.add(time_s, np.array([[time_s, 0.0], [0.0, time_s]]))
               for time_s in (0.0, 10.0, 20.0, 30.0))
    tracks = history.tracks()
    assert tracks.shape == (3, 2, 2)
    np.testing.assert_array_equal(tracks[:, 0, 0], [10.0, 20.0, 30.0])
    history.add(5.0, np.zeros((2, 2)))
    assert history.tracks().shape == (1, 2, 2)
    assert TrackHistory(keep_s=5.0).tracks().shape == (0, 0, 2)
    sparse = TrackHistory(keep_s=100.0, sample_s=30.0)
    taken = [sparse.add(float(time_s), np.array([[float(time_s), 0.0]]))
             for time_s in range(0, 100, 10)]
    assert taken == [True, False, False, True, False, False, True, False, False, True]
    np.testing.assert_array_equal(sparse.tracks()[:, 0, 0], [0.0, 30.0, 60.0, 90.0])


def test_the_goal_pdf_grid_peaks_at_100_on_the_mode_row_major_from_the_origin():
    mixture = GaussianMixture(means=[[7500.0, 1500.0]], covariances=[np.eye(2) * 1e6],
                              weights=[1.0], roi=ROI)
    values, cell_m = density_grid(mixture, ROI, cell_m=1000.0)
    assert values.shape == (6, 10) and values.dtype == np.int8 and cell_m == 1000.0
    row, column = np.unravel_index(np.argmax(values), values.shape)
    assert values[row, column] == 100 and (row, column) in {(1, 7), (1, 6), (0, 7)}
    assert values.min() >= 0 and values[5, 0] < 5
