"""Grouping of ridge points into segments (rodvision.detection.segments): fast paths equal their plain forms."""

import numpy as np
import pytest

from rodvision.detection.segments import (_group_medians, _half_angle, _neighbours, _spread_about_lines,
                                _strongest_first, _weighted_moments)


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


def test_group_medians_are_those_of_each_group():
    rng = np.random.default_rng(6)
    n_labels = 40
    label = rng.integers(0, n_labels - 3, 3000)  # the last three groups empty
    values = rng.normal(size=label.size).round(1)  # many ties
    values[label == 5] = 2.5  # a group of one value
    medians = _group_medians(label, values, n_labels)
    for g in range(n_labels):
        members = values[label == g]
        assert medians[g] == np.median(members) if members.size else np.isnan(medians[g])


def test_moments_and_spread_about_lines_are_their_numpy_sums():
    """The same sums, in the same order, as np.bincount takes them; an empty group has weight 1
    and no extent."""
    rng = np.random.default_rng(10)
    n_labels = 30
    label = rng.integers(0, n_labels - 2, 2000)
    w, x, y = rng.random(label.size), rng.normal(size=label.size) * 50, rng.normal(size=label.size) * 50
    mx, my, cxx, cyy, cxy = _weighted_moments(label, w, x, y, n_labels)
    weight = np.bincount(label, w, n_labels)
    weight = np.where(weight > 0, weight, 1.0)
    assert np.array_equal(mx, np.bincount(label, w * x, n_labels) / weight)
    assert np.array_equal(my, np.bincount(label, w * y, n_labels) / weight)
    dx, dy = x - mx[label], y - my[label]
    for moment, product in ((cxx, w * dx * dx), (cyy, w * dy * dy), (cxy, w * dx * dy)):
        assert np.array_equal(moment, np.bincount(label, product, n_labels))
    theta = rng.uniform(0, np.pi, n_labels)
    ux, uy = np.cos(theta), np.sin(theta)
    s_min, s_max, across_sq = _spread_about_lines(label, x, y, mx, my, ux, uy)
    along, across = dx * ux[label] + dy * uy[label], -dx * uy[label] + dy * ux[label]
    for g in range(n_labels):
        members = label == g
        if members.any():
            assert (s_min[g], s_max[g]) == (along[members].min(), along[members].max())
        else:
            assert (s_min[g], s_max[g]) == (np.inf, -np.inf)
    assert np.array_equal(across_sq, np.bincount(label, across * across, n_labels))


def test_weighted_moments_want_labels_in_range():
    with pytest.raises(ValueError, match="out of range"):
        _weighted_moments(np.array([0, 3]), np.ones(2), np.zeros(2), np.zeros(2), 3)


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
