"""Contacts: pairs of rods closer than a gap tolerance, the contact number and its dependence on
that tolerance (with and without rattlers)."""

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from rodsim.geometry import bounding_radius, rod_gaps, shape_code
from rodsim.errors import InputError
from rodvision.measures.rods import check_gap_tolerance, rod_arrays

CONTACT_GAPS_D = (0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5)
"""The gaps (D) at which :func:`contact_numbers_vs_gap` counts contacts by default."""
RATTLER_CONTACTS = 2
"""A rod with fewer contacts than this is a rattler: nothing holds it in place."""


def contacts(table, gap_tol_d, shape="rectangle"):
    """All pairs of rods whose exact gap (:func:`rodsim.geometry.rod_gap`) is within the tolerance.

    Parameters
    ----------
    table : pandas.DataFrame or RodArrays
        A rod table (D).
    gap_tol_d : float
        Gap tolerance in D: a pair with gap <= ``gap_tol_d`` touches (overlapping rods, gap 0,
        always do). Simulated piles need a small one, photos one of a pixel or two.
    shape : {"rectangle", "spherocylinder"}

    Returns
    -------
    pandas.DataFrame
        One row a contact: ``i``, ``j`` (row positions in the table, i < j) and ``gap_d``.
    """
    gap_tol_d = check_gap_tolerance(gap_tol_d)
    code = shape_code(shape)
    rods = rod_arrays(table)
    reach = 2.0 * bounding_radius(float(rods.length.max()), float(rods.diameter.max()), code) + gap_tol_d
    pairs = cKDTree(np.column_stack([rods.x, rods.y])).query_pairs(reach, output_type="ndarray")
    pairs = np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2)
    gaps = rod_gaps(rods.x, rods.y, rods.theta_rad, rods.length, rods.diameter, code, pairs)
    touching = gaps <= gap_tol_d
    order = np.lexsort((pairs[touching, 1], pairs[touching, 0]))
    return pd.DataFrame(
        {"i": pairs[touching, 0][order], "j": pairs[touching, 1][order], "gap_d": gaps[touching][order]}
    )


def contact_numbers(n_rods, contact_pairs):
    """Contacts of each rod: an int array of length ``n_rods`` from the output of :func:`contacts`."""
    return np.bincount(contact_pairs["i"], minlength=n_rods) + np.bincount(contact_pairs["j"], minlength=n_rods)


def contact_distribution(numbers):
    """The distribution of contact numbers.

    Returns
    -------
    pandas.DataFrame
        ``contacts`` (0 .. max), ``n_rods`` and ``fraction`` of the rods with that many.
    """
    numbers = np.asarray(numbers, dtype=int)
    counts = np.bincount(numbers) if numbers.size else np.zeros(1, dtype=int)
    return pd.DataFrame(
        {
            "contacts": np.arange(counts.size),
            "n_rods": counts,
            "fraction": counts / max(numbers.size, 1),
        }
    )


def contact_numbers_vs_gap(table, gaps_d=CONTACT_GAPS_D, shape="rectangle", counted=None, touching=None):
    """The mean contact number against the gap at which two rods count as touching.

    With c_i(g) the contacts of rod i at gap g (pairs with gap <= g, counted with every rod of
    the table) and C the counted rods:

    ``<c>(g) = (1 / |C|) sum over i in C of c_i(g)``, and ``<c>_nr(g)`` the same mean over C_nr,
    where C_nr are the counted rods with at least :data:`RATTLER_CONTACTS` contacts (the
    rattlers, rods with fewer, left out; their contacts with the others still count for those).

    Parameters
    ----------
    table : pandas.DataFrame or RodArrays
        A rod table (D).
    gaps_d : sequence of float
        Gaps in D (non-negative).
    shape : {"rectangle", "spherocylinder"}
    counted : numpy.ndarray of bool, optional
        Which rods to average over (for example the bulk window's); default all.
    touching : pandas.DataFrame, optional
        :func:`contacts` of the table at a gap at least ``max(gaps_d)``, if already known.

    Returns
    -------
    pandas.DataFrame
        One row a gap: ``gap_d``, ``contact_number``, ``contact_number_no_rattlers``,
        ``rattler_fraction`` (of the counted rods) and ``n_rods`` (counted); NaN where no rod
        is counted.
    """
    gaps_d = np.asarray([check_gap_tolerance(gap) for gap in np.atleast_1d(gaps_d)], dtype=float)
    if gaps_d.size == 0:
        raise InputError("gaps_d: give at least one gap")
    rods = rod_arrays(table)
    counted = np.ones(rods.n, dtype=bool) if counted is None else np.asarray(counted, dtype=bool)
    if touching is None:
        touching = contacts(rods, float(gaps_d.max()), shape)
    rows = []
    for gap in gaps_d:
        numbers = contact_numbers(rods.n, touching[touching["gap_d"] <= gap])[counted]
        held = numbers >= RATTLER_CONTACTS
        rows.append({
            "gap_d": gap,
            "contact_number": numbers.mean() if numbers.size else np.nan,
            "contact_number_no_rattlers": numbers[held].mean() if held.any() else np.nan,
            "rattler_fraction": 1.0 - held.mean() if numbers.size else np.nan,
            "n_rods": int(numbers.size),
        })
    return pd.DataFrame(rows, columns=["gap_d", "contact_number", "contact_number_no_rattlers", "rattler_fraction", "n_rods"])
