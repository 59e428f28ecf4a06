"""Contacts against exact counts and against shapely distances."""

import numpy as np
import pytest

from rodsim.errors import InputError
from rodvision.measures import contact_distribution, contact_numbers, contacts
from test_measures_cases import brick, random_sequential, rod_table, shapely_gaps


def test_brick_pattern_has_the_exact_contact_count():
    table, _, n_contacts = brick(n_rows=12, n_per_row=8, row_gap_d=0.02, tip_gap_d=0.01)
    pairs = contacts(table, gap_tol_d=0.05)
    assert len(pairs) == n_contacts
    np.testing.assert_allclose(np.unique(pairs["gap_d"].round(9)), [0.01, 0.02], atol=1e-9)
    numbers = contact_numbers(len(table), pairs)
    assert numbers.max() == 6  # two in the row, two above, two below
    assert len(contacts(table, gap_tol_d=0.015)) == 12 * 7 - 6  # only tip-to-tip pairs are this close


@pytest.mark.parametrize("shape", ["rectangle", "spherocylinder"])
def test_matches_shapely_distances(shape):
    table = random_sequential(n=250, width=90.0, height=90.0, seed=11, shape=shape)
    tolerance = 0.3
    gaps = shapely_gaps(table, shape)
    expected = {(i, j) for i, j in zip(*np.nonzero(np.triu(gaps < tolerance, k=1)))}
    found = contacts(table, tolerance, shape=shape)
    assert len(expected) > 20
    assert set(zip(found["i"], found["j"])) == expected
    np.testing.assert_allclose(found["gap_d"], gaps[found["i"], found["j"]], atol=2e-4)


def test_overlapping_rods_touch_and_far_rods_do_not():
    table = rod_table([0.0, 3.0, 40.0], [0.0, 0.0, 0.0], [0.0, 90.0, 0.0], 10.0)
    pairs = contacts(table, gap_tol_d=0.0)
    assert list(zip(pairs["i"], pairs["j"])) == [(0, 1)]
    assert pairs["gap_d"].iloc[0] == 0.0


def test_distribution_counts_rods():
    distribution = contact_distribution([0, 2, 2, 3])
    assert list(distribution["n_rods"]) == [1, 0, 2, 1]
    assert distribution["fraction"].sum() == pytest.approx(1.0)


def test_bad_tolerance_and_shape_are_refused():
    table = brick(n_rows=2, n_per_row=2)[0]
    with pytest.raises(InputError, match="gap_tol_d"):
        contacts(table, gap_tol_d=-1)
    with pytest.raises(InputError, match="shape"):
        contacts(table, gap_tol_d=0.1, shape="ellipse")
