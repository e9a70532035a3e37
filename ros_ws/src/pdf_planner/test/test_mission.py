"""The mission's statistics: running AUV-AUV separation minima."""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial.distance import pdist, squareform

from pdf_planner.core.simulation.mission import fold_nearest_separations


def nearest_by_scipy(positions: np.ndarray) -> np.ndarray:
    distances = squareform(pdist(positions))
    np.fill_diagonal(distances, math.inf)
    return distances.min(axis=1)


def test_nearest_separations_are_scipys_to_the_bit_and_only_ever_fall():
    rng = np.random.default_rng(5)
    first, second = rng.uniform(0.0, 90000.0, size=(2, 200, 2))
    minima = np.full(200, math.inf)
    fold_nearest_separations(first, minima)
    np.testing.assert_array_equal(minima, nearest_by_scipy(first))
    fold_nearest_separations(second, minima)
    np.testing.assert_array_equal(minima, np.minimum(nearest_by_scipy(first),
                                                     nearest_by_scipy(second)))
    pair = np.full(2, math.inf)
    fold_nearest_separations(np.array([[0.0, 0.0], [3.0, 4.0]]), pair)
    np.testing.assert_array_equal(pair, [5.0, 5.0])
