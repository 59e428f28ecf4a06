"""Grouping of ridge points into segments (rodvision.segments): fast paths equal their plain forms."""

import numpy as np
import pytest

from rodvision.segments import _group_medians, _half_angle, _neighbours, _select, _strongest_first, group_range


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



def test_half_angle_is_the_unit_vector_along_half_the_angle():
    rng = np.random.default_rng(5)
    vectors = [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (-1.0, 1e-300), (-1.0, -1e-300), (-3.0, 0.0)]
    vectors += [tuple(v) for v in rng.normal(size=(200, 2)) * 10.0 ** rng.uniform(-8, 8, (200, 1))]
    for a, b in vectors:
        ux, uy = _half_angle(a, b)
        half = 0.5 * np.arctan2(b, a)
        assert abs(np.hypot(ux, uy) - 1.0) < 1e-15
        assert abs(ux * np.sin(half) - uy * np.cos(half)) < 1e-15  # parallel, either sign


def test_half_angle_of_the_zero_vector_is_the_x_axis():
    assert _half_angle(0.0, 0.0) == (1.0, 0.0)


def test_group_medians_and_ranges_are_those_of_each_group():
    rng = np.random.default_rng(6)
    n_labels = 40
    label = rng.integers(0, n_labels - 3, 3000)  # the last three groups empty
    values = rng.normal(size=label.size).round(1)  # many ties
    values[label == 5] = 2.5  # a group of one value
    medians = _group_medians(label, values, n_labels)
    low, high = group_range(label, values, n_labels)
    for g in range(n_labels):
        members = values[label == g]
        if members.size:
            assert medians[g] == np.median(members)
            assert (low[g], high[g]) == (members.min(), members.max())
        else:
            assert np.isnan(medians[g]) and (low[g], high[g]) == (np.inf, -np.inf)


def test_select_is_the_kth_smallest():
    rng = np.random.default_rng(7)
    for size in (1, 2, 5, 64, 301):
        values = rng.integers(0, 10, size).astype(float)
        for k in (0, size // 2, size - 1):
            shuffled = rng.permutation(values)
            assert _select(shuffled, k) == np.sort(values)[k]
            assert shuffled[k:].min() == shuffled[k] and np.array_equal(np.sort(shuffled), np.sort(values))


def test_neighbours_are_the_points_of_each_window_row_by_row():
    rng = np.random.default_rng(8)
    shape = (30, 45)
    rows, cols = np.nonzero(rng.random(shape) < 0.3)  # raster order
    for reach in (1, 2):
        start, found = _neighbours(rows, cols, shape, reach)
        for k in range(rows.size):
            near = np.flatnonzero((np.abs(rows - rows[k]) <= reach) & (np.abs(cols - cols[k]) <= reach))
            assert np.array_equal(found[start[k]:start[k + 1]], near[near != k])


def test_neighbours_want_points_in_raster_order():
    with pytest.raises(ValueError, match="raster order"):
        _neighbours(np.array([3, 2]), np.array([0, 0]), (5, 5), 1)
