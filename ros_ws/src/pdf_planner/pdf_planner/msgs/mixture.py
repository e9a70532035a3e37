"""GaussianMixture message <-> core GaussianMixture snapshot, validating what is received."""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time

from pdf_planner.core.density.mixture import GaussianMixture
from pdf_planner.core.scenario import Roi
from pdf_planner_msgs.msg import GaussianMixture as GaussianMixtureMsg


def encode_mixture(mixture: GaussianMixture, *, time_s: float, valid_until_s: float,
                   stamp: Time, collocation_index: int = -1,
                   track_detection_probability: float = math.nan,
                   uniform_track_detection_probability: float = math.nan) -> GaussianMixtureMsg:
    """Fill a GaussianMixture message from a snapshot of eq. 9 at simulated time time_s."""
    msg = GaussianMixtureMsg()
    msg.stamp = stamp
    msg.time_s = float(time_s)
    msg.valid_until_s = float(valid_until_s)
    msg.collocation_index = int(collocation_index)
    msg.roi_x_min, msg.roi_x_max = 0.0, float(mixture.roi.length_x_m)
    msg.roi_y_min, msg.roi_y_max = 0.0, float(mixture.roi.length_y_m)
    msg.mean_x = mixture.means[:, 0].tolist()
    msg.mean_y = mixture.means[:, 1].tolist()
    msg.cov_xx = mixture.covariances[:, 0, 0].tolist()
    msg.cov_xy = mixture.covariances[:, 0, 1].tolist()
    msg.cov_yy = mixture.covariances[:, 1, 1].tolist()
    msg.weights = mixture.weights.tolist()
    msg.track_detection_probability = float(track_detection_probability)
    msg.uniform_track_detection_probability = float(uniform_track_detection_probability)
    return msg


def decode_mixture(msg: GaussianMixtureMsg) -> GaussianMixture:
    """The core snapshot of a received message.

    Raises:
        ValueError: naming the field, for NaN, arrays of unequal length, an ROI not of the form
            [0, L1] x [0, L2], weights outside [0, 1] or not summing to 1, covariances that are
            not positive definite, or means outside the ROI.
    """
    bounds = {'roi_x_min': msg.roi_x_min, 'roi_x_max': msg.roi_x_max,
              'roi_y_min': msg.roi_y_min, 'roi_y_max': msg.roi_y_max, 'time_s': msg.time_s}
    for name, value in bounds.items():
        if not math.isfinite(value):
            raise ValueError(f'GaussianMixture.{name}: must be finite, got {value}')
    if msg.roi_x_min != 0.0 or msg.roi_y_min != 0.0:
        raise ValueError('GaussianMixture.roi_x_min/roi_y_min: the local ROI frame starts at 0')
    if not (msg.roi_x_max > 0.0 and msg.roi_y_max > 0.0):
        raise ValueError('GaussianMixture.roi_x_max/roi_y_max: must be > 0')
    fields = ('mean_x', 'mean_y', 'cov_xx', 'cov_xy', 'cov_yy', 'weights')
    arrays = {name: np.asarray(getattr(msg, name), dtype=float) for name in fields}
    count = len(arrays['weights'])
    if count < 1:
        raise ValueError('GaussianMixture.weights: no components')
    for name, values in arrays.items():
        if len(values) != count:
            raise ValueError(f'GaussianMixture.{name}: {len(values)} entries, expected {count} '
                             f'(one per weight)')
        if not np.all(np.isfinite(values)):
            raise ValueError(f'GaussianMixture.{name}: contains NaN or inf')
    covariances = np.empty((count, 2, 2))
    covariances[:, 0, 0] = arrays['cov_xx']
    covariances[:, 0, 1] = covariances[:, 1, 0] = arrays['cov_xy']
    covariances[:, 1, 1] = arrays['cov_yy']
    roi = Roi(length_x_m=float(msg.roi_x_max), length_y_m=float(msg.roi_y_max))
    try:
        return GaussianMixture(means=np.stack([arrays['mean_x'], arrays['mean_y']], axis=-1),
                               covariances=covariances, weights=arrays['weights'], roi=roi)
    except ValueError as error:
        raise ValueError(f'GaussianMixture: {error}') from None
