"""The analytic Q~(r) of a pile whose rods take every non-overlapping orientation equally.

A fixed rod lies along the x axis with its centre at the origin. A second, equal rod has its
centre at distance r in direction phi and any angle theta that does not overlap the first
(the allowed set, a union of intervals in general). With every allowed (phi, theta) equally
likely,

    Q~(r) = integral dphi integral_allowed cos(2 theta) dtheta / integral dphi integral_allowed dtheta.

The overlap test is :func:`rodsim.geometry.rod_gap` (gap 0 means touching or overlapping), on a
theta grid whose cells that change from allowed to not are bisected to the exact interval
ends, so the integral over each interval is exact: (sin 2b - sin 2a) / 2.
"""

import numpy as np
from numba import njit

from rodsim.errors import InputError
from rodsim.geometry import bounding_radius, rod_gap, shape_code


@njit(cache=True)
def _allowed(x, y, theta, diameter, shape):
    """Whether a unit rod centred at (x, y) at angle theta misses the fixed rod (gap > 0)."""
    return rod_gap(0.0, 0.0, 0.0, 1.0, diameter, x, y, theta, 1.0, diameter, shape) > 0.0


@njit(cache=True)
def _allowed_grid(x, y, theta, diameter, shape):
    """:func:`_allowed` at every centre (x[i, j], y[i, j]) and every angle theta[k]: (i, j, k)."""
    state = np.empty((x.shape[0], x.shape[1], theta.size), dtype=np.bool_)
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            for k in range(theta.size):
                state[i, j, k] = _allowed(x[i, j], y[i, j], theta[k], diameter, shape)
    return state


@njit(cache=True)
def _interval_ends(x, y, a, b, leaving, diameter, shape, bisections):
    """Bisect each cell [a, b] of theta (centre (x, y)) to where the allowed state changes; the
    state at a is ``leaving`` (allowed there, not at b) or its opposite. Returns the mid-points
    of the last brackets."""
    ends = np.empty(a.size)
    for c in range(a.size):
        lo, hi = a[c], b[c]
        for _ in range(bisections):
            mid = 0.5 * (lo + hi)
            if _allowed(x[c], y[c], mid, diameter, shape) == leaving[c]:
                lo = mid
            else:
                hi = mid
        ends[c] = 0.5 * (lo + hi)
    return ends


def touching_range(alpha=None, shape="rectangle"):
    """Closest approach and largest touching separation of two rod centres, in L.

    Returns
    -------
    (float, float)
        ``(r_min_L, r_max_L)``: 0 and 1 for zero width; for finite width 1 / alpha and the
        longest centre distance at which two rods can still touch (rectangle
        sqrt(1 + 1 / alpha^2), corner to corner; spherocylinder 1, tip to tip).
    """
    if alpha is None:
        return 0.0, 1.0
    return 1.0 / alpha, 2.0 * bounding_radius(1.0, 1.0 / alpha, shape_code(shape))


def analytic_correlation(r_over_L, alpha=None, shape="rectangle", n_phi=48, n_theta=256, bisections=40):
    """Q~(r) for rods that take all allowed orientations with equal probability.

    Parameters
    ----------
    r_over_L : array_like
        Centre separations in rod lengths L.
    alpha : float, optional
        Aspect ratio L / D; ``None`` for rods of zero width (segments).
    shape : {"rectangle", "spherocylinder"}
        Rod shape when ``alpha`` is given.
    n_phi : int
        Intervals of the trapezoid rule in phi over a quarter turn (the problem is mirror
        symmetric in both axes; the ends 0 and pi/2 are on the grid).
    n_theta : int
        Grid of second-rod angles over a half turn (even, so theta = 0 is on it); cells where
        the allowed state changes are bisected ``bisections`` times.

    Returns
    -------
    numpy.ndarray
        Q~ at each r: tends to 1 as r falls to the closest approach (0, or D = L / alpha), is
        exactly 0 from the largest touching separation on (see :func:`touching_range`) and NaN
        below the closest approach, where no orientation is allowed.
    """
    if alpha is not None and (not np.isfinite(alpha) or alpha < 1):
        raise InputError(f"alpha: must be a number of at least 1 (or None for zero width), got {alpha!r}")
    if int(n_phi) != n_phi or n_phi < 1 or int(n_theta) != n_theta or n_theta < 4 or n_theta % 2:
        raise InputError("n_phi, n_theta: need a positive integer and an even integer of at least 4")
    r = np.atleast_1d(np.asarray(r_over_L, dtype=float))
    if not np.isfinite(r).all() or (r < 0).any():
        raise InputError("r_over_L: separations must be finite and non-negative")
    code = shape_code("spherocylinder" if alpha is None else shape)
    diameter = 0.0 if alpha is None else 1.0 / alpha
    r_min, r_max = touching_range(alpha, shape)
    result = np.zeros(r.shape)
    result[r < r_min] = np.nan
    active = np.flatnonzero((r >= r_min) & (r < r_max))
    if active.size == 0:
        return result

    phi = np.arange(n_phi + 1) * (0.5 * np.pi / n_phi)  # trapezoid rule, ends at 0 and pi/2
    phi_weight = np.ones(n_phi + 1)
    phi_weight[[0, -1]] = 0.5
    theta = -0.5 * np.pi + np.arange(n_theta + 1) * (np.pi / n_theta)  # cyclic: last = first + pi
    centre_x = r[active][:, None] * np.cos(phi)[None, :]
    centre_y = r[active][:, None] * np.sin(phi)[None, :]
    state = _allowed_grid(centre_x, centre_y, theta[:-1], diameter, code)
    state = np.concatenate([state, state[..., :1]], axis=-1)  # theta + pi is the same rod
    lo, hi = state[..., :-1], state[..., 1:]
    theta_lo, theta_hi = theta[:-1], theta[1:]
    # Fully allowed cells, then the allowed part of each cell whose state changes.
    whole = lo & hi
    integral = np.where(whole, 0.5 * (np.sin(2 * theta_hi) - np.sin(2 * theta_lo)), 0.0).sum(axis=2)
    measure = np.where(whole, theta_hi - theta_lo, 0.0).sum(axis=2)
    change = np.nonzero(lo != hi)
    if change[0].size:
        leaving = lo[change]  # allowed at a, not at b
        start, stop = theta_lo[change[2]], theta_hi[change[2]]
        end = _interval_ends(centre_x[change[:2]], centre_y[change[:2]], start, stop, leaving, diameter, code, bisections)
        start_part = np.where(leaving, start, end)
        stop_part = np.where(leaving, end, stop)
        np.add.at(integral, change[:2], 0.5 * (np.sin(2 * stop_part) - np.sin(2 * start_part)))
        np.add.at(measure, change[:2], stop_part - start_part)
    integral, measure = integral @ phi_weight, measure @ phi_weight
    with np.errstate(invalid="ignore", divide="ignore"):
        result[active] = np.where(measure > 0, integral / measure, np.nan)
    return result
