"""Grouping of ridge points into segments (rodvision.segments): fast paths equal their plain forms."""

import numpy as np
import pandas as pd

from rodvision.segments import _group_medians, _strongest_first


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


def test_group_medians_are_pandas_groupby_medians():
    rng = np.random.default_rng(4)
    for n_values, n_groups in ((0, 3), (1, 1), (7, 2), (2000, 150)):
        label = rng.integers(0, n_groups, n_values)
        values = rng.normal(size=n_values).astype(np.float32)
        ties = rng.integers(0, max(n_values, 1), (2, n_values // 3))
        values[ties[0]] = values[ties[1]]
        count = np.bincount(label, minlength=n_groups)
        expected = pd.Series(values.astype(float)).groupby(label).median().reindex(range(n_groups)).to_numpy()
        assert np.array_equal(_group_medians(values, label, count), expected, equal_nan=True)
