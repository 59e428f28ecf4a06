"""Contacts: pairs of rods closer than a gap tolerance, and the contact number."""

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from rodsim.geometry import bounding_radius, rod_gaps, shape_code
from rodvision.measures.rods import check_gap_tolerance, rod_arrays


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
