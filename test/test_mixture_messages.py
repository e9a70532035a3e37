"""GaussianMixture message <-> core snapshot: round trip and validation of received messages."""
from __future__ import annotations

import math

import numpy as np
import pytest
from builtin_interfaces.msg import Time

from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.scenario import Roi
from pdf_planner.msgs.mixture import decode_mixture, encode_mixture

ROI = Roi(length_x_m=90000.0, length_y_m=82510.0)


def snapshot() -> GaussianMixture:
    return GaussianMixture(
        means=np.array([[10000.0, 20000.0], [60000.0, 50000.0]]),
        covariances=np.array([[[4e7, 1e7], [1e7, 3e7]], [[5e7, -2e7], [-2e7, 6e7]]]),
        weights=np.array([0.25, 0.75]), roi=ROI)


def message():
    return encode_mixture(snapshot(), time_s=120.0, valid_until_s=180.0,
                          stamp=Time(sec=120), collocation_index=-1,
                          track_detection_probability=0.04,
                          uniform_track_detection_probability=0.01)


def test_round_trip_keeps_the_mixture():
    msg = message()
    assert (msg.time_s, msg.valid_until_s, msg.stamp.sec) == (120.0, 180.0, 120)
    assert (msg.roi_x_max, msg.roi_y_max) == (90000.0, 82510.0)
    back = decode_mixture(msg)
    original = snapshot()
    np.testing.assert_array_equal(back.means, original.means)
    np.testing.assert_array_equal(back.covariances, original.covariances)
    np.testing.assert_array_equal(back.weights, original.weights)
    points = np.array([[12000.0, 21000.0], [50000.0, 40000.0]])
    np.testing.assert_array_equal(back.density(points), original.density(points))


@pytest.mark.parametrize('field, value, error', [
    ('weights', [0.5, 0.6], 'GaussianMixture: weights: must sum to 1'),
    ('weights', [1.5, -0.5], r'GaussianMixture: weights: each must be in \[0, 1\]'),
    ('weights', [], 'GaussianMixture.weights: no components'),
    ('mean_x', [1000.0], 'GaussianMixture.mean_x: 1 entries, expected 2'),
    ('cov_xy', [1e7, math.nan], 'GaussianMixture.cov_xy: contains NaN'),
    ('cov_xy', [1e8, -2e7], r'covariances\[0\]: not positive definite'),
    ('cov_xx', [-4e7, 5e7], r'covariances\[0\]: not positive definite'),
    ('mean_y', [20000.0, 90000.0], r'means\[1\].*outside the ROI'),
    ('roi_x_max', math.nan, 'GaussianMixture.roi_x_max: must be finite'),
    ('roi_x_min', 5.0, 'the local ROI frame starts at 0'),
    ('roi_y_max', 0.0, 'roi_y_max: must be > 0'),
])
def test_received_message_is_validated(field, value, error):
    msg = message()
    setattr(msg, field, value)
    with pytest.raises(ValueError, match=error):
        decode_mixture(msg)
