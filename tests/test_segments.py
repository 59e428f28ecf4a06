"""Grouping of ridge points into segments (rodvision.segments): fast paths equal their plain forms."""

import numpy as np

from rodvision.segments import _strongest_first


def test_strongest_first_is_the_stable_argsort_of_minus_the_values():
    rng = np.random.default_rng(3)
    for scale in (1e-30, 1.0, 1e30):
        values = (rng.normal(size=2000) * scale).astype(np.float32)
        values[rng.integers(0, 2000, 700)] = values[rng.integers(0, 2000, 700)]  # ties
        values[:12] = [0.0, -0.0, np.inf, -np.inf, 1e-45, -1e-45, 0.0, -0.0, 1.0, 1.0, -1.0, -1.0]
        order = _strongest_first(values)
        assert order.dtype == np.int64
        assert np.array_equal(order, np.argsort(-values, kind="stable"))


def test_strongest_first_of_no_values_is_empty():
    assert _strongest_first(np.zeros(0, np.float32)).size == 0

