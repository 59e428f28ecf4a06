"""Orientational correlation Q~(r) = <cos 2 (theta_i - theta_j)> over pairs at centre separation r."""

import numba
import numpy as np
import pandas as pd

from rodsim.errors import InputError
from rodvision.measures.order import angle_distribution, q_infinity
from rodvision.measures.rods import rod_arrays


@numba.njit(cache=True)
def _binned_pairs(x, y, theta, reach, length, dr_L, n_bins):
    """Pair count and sum of cos 2 (theta_i - theta_j) in each bin of centre separation
    (``dr_L`` lengths L wide, the last one open to ``reach``), over every pair closer than
    ``reach`` (D).

    The rods are sorted into square cells of side ``reach``; each rod meets the rods after it
    in its own cell and every rod of the four cells after it among its neighbours (right, and
    the three above), so that each pair is met once.
    """
    x0, y0 = x.min(), y.min()
    columns = int((x.max() - x0) / reach) + 1
    rows = int((y.max() - y0) / reach) + 1
    cell = ((y - y0) / reach).astype(np.int64) * columns + ((x - x0) / reach).astype(np.int64)
    order = np.argsort(cell, kind="mergesort")
    cell_start = np.searchsorted(cell[order], np.arange(rows * columns + 1))
    cos2, sin2 = np.cos(2.0 * theta), np.sin(2.0 * theta)
    counts = np.zeros(n_bins, dtype=np.int64)
    sums = np.zeros(n_bins)
    for a in range(order.size):
        i = order[a]
        row, column = cell[i] // columns, cell[i] % columns
        for step_row, step_column in ((0, 0), (0, 1), (1, -1), (1, 0), (1, 1)):
            near_row, near_column = row + step_row, column + step_column
            if near_row >= rows or near_column < 0 or near_column >= columns:
                continue
            near = near_row * columns + near_column
            first = a + 1 if near == cell[i] else cell_start[near]
            for b in range(first, cell_start[near + 1]):
                j = order[b]
                squared = (x[i] - x[j]) ** 2 + (y[i] - y[j]) ** 2
                if squared > reach * reach:
                    continue
                index = min(int(np.sqrt(squared) / length / dr_L), n_bins - 1)
                counts[index] += 1
                sums[index] += cos2[i] * cos2[j] + sin2[i] * sin2[j]  # cos 2 (theta_i - theta_j)
    return counts, sums


def orientational_correlation(table, r_max_L=3.0, dr_L=0.05, q_inf=None, angle_bins=36):
    """Q~(r) over all pairs of rods whose centres are between r and r + dr apart.

    Parameters
    ----------
    table : pandas.DataFrame or RodArrays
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
    counts, sums = _binned_pairs(rods.x, rods.y, rods.theta_rad, n_bins * dr_L * length, length, dr_L, n_bins)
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
