"""Orientational order: Q, the angle distribution P(theta), Q_h(h), Q~_inf and its check against Q^2.

Angles are those of the rod table: theta in (-90, 90] degrees, counter-clockwise from horizontal.
Q = <cos 2 theta> is +1 for all horizontal rods, -1 for all vertical, 0 for isotropic.
"""

import numpy as np
import pandas as pd

from rodsim.errors import InputError
from rodvision.measures.rods import rod_arrays


def order_parameter(table):
    """Q = <cos 2 theta> over all rods of a rod table.

    Returns
    -------
    (float, float)
        Q and its standard error (sample standard deviation of cos 2 theta over sqrt(n)).

    Examples
    --------
    >>> import pandas as pd
    >>> table = pd.DataFrame({"x": [5.0, 15.0, 25.0, 40.0], "y": 0.5, "angle_deg": [0.0, 0.0, 0.0, 90.0],
    ...                       "length": 8.0, "diameter": 1.0})
    >>> q, q_err = order_parameter(table)
    >>> float(q)
    0.5
    """
    return order_parameter_of_angles(np.rad2deg(rod_arrays(table).theta_rad))


def order_parameter_of_angles(angle_deg):
    """Q = <cos 2 theta> and its standard error from angles alone (degrees); NaN when empty.

    For tables without pile columns, such as a detector's pixel table.
    """
    cos2 = np.cos(2.0 * np.deg2rad(np.asarray(angle_deg, dtype=float)))
    mean = cos2.mean() if cos2.size else np.nan
    error = cos2.std(ddof=1) / np.sqrt(cos2.size) if cos2.size > 1 else np.nan
    return float(mean), float(error)


def angle_distribution(table, bins=36):
    """P(theta): the distribution of rod angles over (-90, 90] degrees.

    Parameters
    ----------
    table : pandas.DataFrame or RodArrays
        A rod table.
    bins : int
        Number of equal bins over the 180 degrees.

    Returns
    -------
    pandas.DataFrame
        ``theta_deg`` (bin centre), ``theta_lo_deg``, ``theta_hi_deg``, ``count``,
        ``P_per_rad`` (probability density per radian; it integrates to 1 over pi radians).
    """
    if int(bins) != bins or bins < 1:
        raise InputError(f"bins: must be a positive integer, got {bins!r}")
    theta_deg = np.rad2deg(rod_arrays(table).theta_rad)
    edges = np.linspace(-90.0, 90.0, int(bins) + 1)
    # (-90, 90]: a bin holds theta in (lo, hi], so mirror the values to use numpy's [lo, hi).
    counts = np.histogram(-theta_deg, bins=edges)[0][::-1]
    width_rad = np.deg2rad(edges[1] - edges[0])
    return pd.DataFrame(
        {
            "theta_deg": 0.5 * (edges[:-1] + edges[1:]),
            "theta_lo_deg": edges[:-1],
            "theta_hi_deg": edges[1:],
            "count": counts,
            "P_per_rad": counts / (counts.sum() * width_rad),
        }
    )


def q_infinity(distribution):
    """Q~_inf = integral of P(theta) P(phi) cos 2(theta - phi) dtheta dphi (the paper's formula).

    Parameters
    ----------
    distribution : pandas.DataFrame
        The output of :func:`angle_distribution`.

    Returns
    -------
    float
        The double integral by the midpoint rule on the bins. It equals ``|<exp(2 i theta)>|^2``
        of the binned angles, the large-separation limit of the orientational correlation.
    """
    theta = np.deg2rad(distribution["theta_deg"].to_numpy(float))
    weight = distribution["P_per_rad"].to_numpy(float) * np.deg2rad(
        (distribution["theta_hi_deg"] - distribution["theta_lo_deg"]).to_numpy(float)
    )
    return float(np.sum(weight[:, None] * weight[None, :] * np.cos(2.0 * (theta[:, None] - theta[None, :]))))


def q_squared_check(table):
    """Q^2 beside the large-separation limit of Q~(r), the paper's consistency check.

    Q~_inf = integral of P(theta) P(phi) cos 2(theta - phi) dtheta dphi expands, with
    cos 2(theta - phi) = cos 2theta cos 2phi + sin 2theta sin 2phi, into

        Q~_inf = Q^2 + S^2,  Q = <cos 2 theta>,  S = <sin 2 theta>,

    so Q~_inf >= Q^2, with equality when P(theta) is mirror-symmetric (S = 0). Here the means
    are over the rods (no bins), so ``Q2_plus_S2`` is :func:`q_infinity` without its binning.

    Returns
    -------
    dict
        ``Q_squared``, ``S``, ``S_err`` (standard error), ``Q2_plus_S2``.
    """
    theta = rod_arrays(table).theta_rad
    q = float(np.cos(2.0 * theta).mean())
    sin2 = np.sin(2.0 * theta)
    s = float(sin2.mean())
    s_err = float(sin2.std(ddof=1) / np.sqrt(sin2.size)) if sin2.size > 1 else np.nan
    return {"Q_squared": q**2, "S": s, "S_err": s_err, "Q2_plus_S2": q**2 + s**2}


def order_vs_height(table, dh_L=0.25):
    """Q_h(h): the order of rods whose centres lie at height h, against h / L.

    Parameters
    ----------
    table : pandas.DataFrame or RodArrays
        A rod table.
    dh_L : float
        Height bin, in rod lengths L (mean length of the table).

    Returns
    -------
    pandas.DataFrame
        ``h_L`` (bin centre), ``h_lo_L``, ``Q_h``, ``Q_h_err`` (standard error), ``n_rods``;
        only bins that hold rods.
    """
    if not np.isfinite(dh_L) or dh_L <= 0:
        raise InputError(f"dh_L: must be a positive number, got {dh_L!r}")
    rods = rod_arrays(table)
    h_L = rods.y / rods.mean_length
    index = np.floor(np.clip(h_L, 0.0, None) / dh_L).astype(int)
    cos2 = np.cos(2.0 * rods.theta_rad)
    n_rods = np.bincount(index)
    total = np.bincount(index, weights=cos2)
    total_sq = np.bincount(index, weights=cos2**2)
    used = n_rods > 0
    mean = total[used] / n_rods[used]
    variance = np.where(n_rods[used] > 1, (total_sq[used] - n_rods[used] * mean**2) / np.maximum(n_rods[used] - 1, 1), np.nan)
    lo = np.flatnonzero(used) * dh_L
    return pd.DataFrame(
        {
            "h_L": lo + 0.5 * dh_L,
            "h_lo_L": lo,
            "Q_h": mean,
            "Q_h_err": np.sqrt(np.clip(variance, 0.0, None) / n_rods[used]),
            "n_rods": n_rods[used],
        }
    )
