"""Order statistics for numba kernels (rodvision.detection.order_stats) equal numba's np.median and np.percentile."""

import numba
import numpy as np

from rodvision.detection.order_stats import median_in_place, percentile_in_place, select


def test_select_is_the_kth_smallest():
    rng = np.random.default_rng(7)
    for size in (1, 2, 5, 64, 301):
        values = rng.integers(0, 10, size).astype(float)
        for k in (0, size // 2, size - 1):
            shuffled = rng.permutation(values)
            assert select(shuffled, k) == np.sort(values)[k]
            assert shuffled[k:].min() == shuffled[k] and np.array_equal(np.sort(shuffled), np.sort(values))


@numba.njit
def _numba_percentile(values, q):
    return np.percentile(values, q)


def test_median_and_percentile_are_numbas_to_the_bit():
    rng = np.random.default_rng(11)
    for size in (1, 2, 3, 4, 7, 50, 51, 400):
        for values in (rng.normal(size=size), rng.integers(0, 5, size).astype(float), rng.random(size).astype(np.float32)):
            assert median_in_place(values.copy()) == np.median(values)
            for q in (10.0, 50.0, 75.0, 90.0):
                assert percentile_in_place(values.copy(), q) == _numba_percentile(values, q)
    assert np.isnan(median_in_place(np.zeros(0)))
