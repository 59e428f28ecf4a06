"""Orientational correlation Q~(r) = <cos 2 (theta_i - theta_j)> over pairs at centre separation r."""

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from rodsim.errors import InputError
from rodvision.measures.order import angle_distribution, q_infinity
from rodvision.measures.rods import rod_arrays


def orientational_correlation(table, r_max_L=3.0, dr_L=0.05, q_inf=None, angle_bins=36):
    """Q~(r) over all pairs of rods whose centres are between r and r + dr apart.

    Parameters
    ----------
    table : pandas.DataFrame
        A rod table.
    r_max_L, dr_L : float
        Largest separation and bin width, in rod lengths L (mean length of the table).
    q_inf : float, optional
        Q~_inf for the normalised curve; by default :func:`q_infinity` of the table's
        :func:`angle_distribution` with ``angle_bins`` bins.

    Returns
    -------
    pandas.DataFrame
        ``r_L`` (bin centre), ``r_lo_L``, ``Q_tilde``, ``Q_tilde_normalised``
        ((Q~ - Q~_inf) / (1 - Q~_inf)) and ``pairs`` (pair count; Q~ is NaN where 0).
    """
    for name, value in (("r_max_L", r_max_L), ("dr_L", dr_L)):
        if not np.isfinite(value) or value <= 0:
            raise InputError(f"{name}: must be a positive number, got {value!r}")
    rods = rod_arrays(table)
    length = rods.mean_length
    n_bins = int(np.ceil(r_max_L / dr_L - 1e-9))
    centres = np.column_stack([rods.x, rods.y])
    pairs = cKDTree(centres).query_pairs(n_bins * dr_L * length, output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    r_L = np.hypot(rods.x[i] - rods.x[j], rods.y[i] - rods.y[j]) / length
    index = np.minimum((r_L / dr_L).astype(int), n_bins - 1)
    counts = np.bincount(index, minlength=n_bins)
    sums = np.bincount(index, weights=np.cos(2.0 * (rods.theta_rad[i] - rods.theta_rad[j])), minlength=n_bins)
    with np.errstate(invalid="ignore", divide="ignore"):
        q_tilde = sums / counts
    if q_inf is None:
        q_inf = q_infinity(angle_distribution(table, bins=angle_bins))
    lo = np.arange(n_bins) * dr_L
    return pd.DataFrame(
        {
            "r_L": lo + 0.5 * dr_L,
            "r_lo_L": lo,
            "Q_tilde": q_tilde,
            "Q_tilde_normalised": (q_tilde - q_inf) / (1.0 - q_inf) if q_inf < 1 else np.nan,
            "pairs": counts,
        }
    )
