"""The angle of repose of a heap, from the slope of its free surface on each side of the top.

The free surface is :func:`rodvision.measures.region.free_surface` on bins ``bin_L`` lengths L
wide. The top is the highest bin (the first of equal ones for the left flank, the last for the
right). Each flank is the bins from the foot (the first bin from the wall that holds a rod) to
the top, the top's bin left out; a least-squares line h = a + b x through the bin centres gives
the angle

    beta = atan(b) (left flank),  beta = atan(-b) (right flank),

in degrees, with the standard error of b carried through: err = err_b / (1 + b^2) in radians.
A rough flat pile gives angles near 0, one flat from wall to wall (its top every bin) none
(NaN); a surface that hangs over cannot be seen by a top envelope, so the angle never exceeds
90 degrees.
"""

import numpy as np
from scipy.stats import linregress

from rodsim.errors import InputError
from rodvision.measures.region import box_width, free_surface
from rodvision.measures.rods import rod_arrays

MIN_FLANK_BINS = 3
"""A flank fitted on fewer bins has no angle (NaN)."""


def surface_profile(table, shape="rectangle", box_width_d=None, bin_L=0.5):
    """The free surface's height over each bin: arrays ``x_d`` (bin centres) and ``height_d``."""
    if not np.isfinite(bin_L) or bin_L <= 0:
        raise InputError(f"bin_L: must be a positive number, got {bin_L!r}")
    rods = rod_arrays(table)
    surface = free_surface(rods, box_width(rods, shape, box_width_d), shape, bin_L=bin_L)
    return 0.5 * (surface.edges_d[:-1] + surface.edges_d[1:]), surface.height_d


def _flank_angle(x_d, height_d):
    """Angle (degrees, from the slope of the fitted line) and its standard error of one flank."""
    if x_d.size < MIN_FLANK_BINS:
        return np.nan, np.nan
    fit = linregress(x_d, height_d)
    return float(np.rad2deg(np.arctan(fit.slope))), float(np.rad2deg(fit.stderr / (1.0 + fit.slope**2)))


def angle_of_repose(table, shape="rectangle", box_width_d=None, bin_L=0.5):
    """The angle of repose of each flank of a heap (see the module docstring for the fit).

    Parameters
    ----------
    table : pandas.DataFrame or RodArrays
        A rod table (D, y up, floor y = 0, left wall x = 0): a simulated pile or a photo's rods.
    shape : {"rectangle", "spherocylinder"}
    box_width_d : float, optional
        Right wall position in D; else the rods' extent.
    bin_L : float
        Width of the free surface's bins, in rod lengths L.

    Returns
    -------
    dict
        ``repose_left_deg``, ``repose_left_err_deg``, ``repose_right_deg``,
        ``repose_right_err_deg`` (each flank: positive where it rises toward the top),
        ``repose_deg`` (mean of the flanks that have one), ``repose_top_x_d`` (middle of the top
        bins), ``repose_bin_L``.
    """
    x_d, height_d = surface_profile(table, shape, box_width_d, bin_L)
    filled = np.flatnonzero(height_d > 0.0)
    top_first = int(np.argmax(height_d))
    top_last = height_d.size - 1 - int(np.argmax(height_d[::-1]))
    left = slice(filled[0], top_first)
    right = slice(top_last + 1, filled[-1] + 1)
    left_deg, left_err = _flank_angle(x_d[left], height_d[left])
    right_deg, right_err = _flank_angle(-x_d[right], height_d[right])  # mirrored: rising toward the top
    sides = [angle for angle in (left_deg, right_deg) if np.isfinite(angle)]
    return {
        "repose_left_deg": left_deg,
        "repose_left_err_deg": left_err,
        "repose_right_deg": right_deg,
        "repose_right_err_deg": right_err,
        "repose_deg": float(np.mean(sides)) if sides else np.nan,
        "repose_top_x_d": float(0.5 * (x_d[top_first] + x_d[top_last])),
        "repose_bin_L": float(bin_L),
    }
