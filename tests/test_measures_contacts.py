"""Contacts against exact counts and against shapely distances."""

import numpy as np
import pandas as pd
import pytest

from rodsim.errors import InputError
from rodvision.measures import contact_distribution, contact_numbers, contact_numbers_vs_gap, contacts
from test_measures_cases import brick, disc_lattice, random_sequential, rod_table, shapely_gaps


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


def _inner(table, n_columns, n_rows):
    """The discs of a lattice of n_columns x n_rows that are not on its edge."""
    column, row = np.arange(len(table)) % n_columns, np.arange(len(table)) // n_columns
    return (column > 0) & (column < n_columns - 1) & (row > 0) & (row < n_rows - 1)


@pytest.mark.parametrize("hexagonal, expected", [(True, [6] * 7), (False, [4] * 6 + [8])])
def test_contacts_against_gap_on_disc_lattices(hexagonal, expected):
    # square: the diagonal neighbours are sqrt(2) - 1 = 0.414 D away; hexagonal: the next at sqrt(3) - 1
    table = disc_lattice(9, 9, hexagonal=hexagonal)
    curve = contact_numbers_vs_gap(table, shape="spherocylinder", counted=_inner(table, 9, 9))
    assert curve["gap_d"].tolist() == [0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5]
    np.testing.assert_allclose(curve["contact_number"], expected)
    np.testing.assert_allclose(curve["contact_number_no_rattlers"], expected)
    assert (curve["rattler_fraction"] == 0.0).all() and (curve["n_rods"] == 49).all()


def test_rattlers_are_left_out_of_the_second_mean():
    lattice = disc_lattice(5, 5, spacing_d=1.1)  # gaps of 0.1 D between neighbours
    loose = rod_table([2.7, 20.0], [4.9 + 1.2, 3.0], 0.0, 1.0)  # 0.2 D above the top row's middle disc; far off
    table = pd.concat([lattice, loose], ignore_index=True)
    counted = np.r_[_inner(lattice, 5, 5), True, True]
    curve = contact_numbers_vs_gap(table, [0.05, 0.15, 0.25], "spherocylinder", counted=counted).set_index("gap_d")
    # 9 inner discs with 0, 4, 4 contacts; the loose discs 0, 0, 1 (the near one at 0.2 D)
    np.testing.assert_allclose(curve["contact_number"], [0.0, 36 / 11, 37 / 11])
    np.testing.assert_allclose(curve["contact_number_no_rattlers"], [np.nan, 4.0, 4.0])
    np.testing.assert_allclose(curve["rattler_fraction"], [1.0, 2 / 11, 2 / 11])


def test_contacts_against_gap_refuses_bad_gaps():
    with pytest.raises(InputError, match="gap_tol_d"):
        contact_numbers_vs_gap(disc_lattice(3, 3), [0.1, -0.1], "spherocylinder")
    with pytest.raises(InputError, match="gaps_d"):
        contact_numbers_vs_gap(disc_lattice(3, 3), [], "spherocylinder")
