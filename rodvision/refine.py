"""From straight ridge segments to rods: chain collinear fragments, cut at the rods' ends, fit.

A rod's bright line fades in over about one diameter from each cut end, and the ridge strength
along it reaches half its plateau ``LINE_END_INSET_D`` diameters plus ``LINE_END_INSET_PX``
pixels inside each tip (measured on rods rendered by :mod:`rodsim.render` at 5 to 12 px/D; a
camera with other optics may need other values). Segments that lie on one line with small gaps
are chained; along each chain the ridge strength is sampled and cut into *runs* where it stays
above half its plateau, so that two rods lying end to end (whose lines both fade at the joint)
come apart, while a fragment broken by noise (a shallow dip) stays whole. A run much longer than
the length prior is cut into rods of about that length at the weakest points of the line.
"""

import numpy as np
import pandas as pd
from scipy.ndimage import map_coordinates
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from rodvision.segments import _angle_as_seen_deg

#: Where the ridge strength along a rod reaches half its plateau, inside each tip:
#: ``LINE_END_INSET_D * D + LINE_END_INSET_PX``.
LINE_END_INSET_D = 0.455
LINE_END_INSET_PX = 0.65
#: Chaining: largest angle between two fragments of one line, degrees.
CHAIN_ANGLE_TOL_DEG = 4.0
#: Chaining: largest lateral offset between two fragments of one line, in diameters.
CHAIN_OFFSET_TOL_D = 0.35
#: Chaining: largest gap between the ends of two fragments of one line, in diameters.
CHAIN_GAP_D = 2.5
#: Profile sampling step along a line, pixels.
PROFILE_STEP_PX = 0.5


def chain_segments(segments, diameter_px):
    """Label segments by the straight line they belong to (collinear fragments share a label).

    Parameters
    ----------
    segments : pandas.DataFrame
        From :func:`rodvision.segments.fit_segments`.
    diameter_px : float
        Rod diameter.

    Returns
    -------
    numpy.ndarray
        Chain label of each segment.
    """
    n = len(segments)
    if n == 0:
        return np.zeros(0, np.int64)
    x, y = segments["x_px"].to_numpy(), segments["y_px"].to_numpy()
    theta = np.deg2rad(segments["angle_deg"].to_numpy())
    ux, uy = np.cos(theta), -np.sin(theta)
    half = 0.5 * segments["extent_px"].to_numpy()
    reach = 2.0 * half.max() + CHAIN_GAP_D * diameter_px
    pairs = cKDTree(np.column_stack([x, y])).query_pairs(reach, output_type="ndarray")
    if len(pairs) == 0:
        return np.arange(n)
    i, j = pairs[:, 0], pairs[:, 1]
    cos_between = np.abs(ux[i] * ux[j] + uy[i] * uy[j])
    dx, dy = x[j] - x[i], y[j] - y[i]
    along_i = dx * ux[i] + dy * uy[i]
    lateral_i = np.abs(-dx * uy[i] + dy * ux[i])
    lateral_j = np.abs(-dx * uy[j] + dy * ux[j])
    gap = np.abs(along_i) - half[i] - half[j]
    linked = (
        (cos_between >= np.cos(np.deg2rad(CHAIN_ANGLE_TOL_DEG)))
        & (np.maximum(lateral_i, lateral_j) <= CHAIN_OFFSET_TOL_D * diameter_px)
        & (gap <= CHAIN_GAP_D * diameter_px)
        & (gap >= -0.5 * diameter_px)
    )
    graph = coo_matrix((np.ones(linked.sum()), (i[linked], j[linked])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


def fit_lines(points, point_chain, n_chains):
    """Weighted total-least-squares line through the ridge points of each chain.

    Returns
    -------
    tuple of numpy.ndarray
        Centroid ``mx``, ``my`` and unit direction ``ux``, ``uy`` (pixel axes) per chain.
    """
    w = points["strength"].astype(float)
    x, y = points["x_px"], points["y_px"]
    weight = np.maximum(np.bincount(point_chain, w, n_chains), 1e-12)
    mx = np.bincount(point_chain, w * x, n_chains) / weight
    my = np.bincount(point_chain, w * y, n_chains) / weight
    dx, dy = x - mx[point_chain], y - my[point_chain]
    cxx = np.bincount(point_chain, w * dx * dx, n_chains)
    cyy = np.bincount(point_chain, w * dy * dy, n_chains)
    cxy = np.bincount(point_chain, w * dx * dy, n_chains)
    theta = 0.5 * np.arctan2(2.0 * cxy, cxx - cyy)
    return mx, my, np.cos(theta), np.sin(theta)


def _runs_above(profile, level):
    """Start and stop indices (stop exclusive) of the runs where ``profile >= level``."""
    above = np.concatenate([[False], profile >= level, [False]])
    edges = np.flatnonzero(np.diff(above.astype(np.int8)))
    return edges[0::2], edges[1::2]


def _crossing(profile, inside, outside, level):
    """Sub-sample position between indices ``inside`` and ``outside`` where the profile crosses ``level``."""
    a, b = profile[inside], profile[outside]
    fraction = (a - level) / (a - b) if a != b else 0.5
    return inside + np.clip(fraction, 0.0, 1.0) * (outside - inside)


def _split_long_run(profile, start, stop, run_px_prior):
    """Cut a run into pieces of about ``run_px_prior`` samples at the profile's weakest points."""
    n_pieces = int(round((stop - start) / run_px_prior)) if run_px_prior else 1
    if n_pieces <= 1:
        return [(start, stop)]
    cuts = [start]
    for k in range(1, n_pieces):
        guess = start + k * (stop - start) / n_pieces
        window = int(0.25 * run_px_prior)
        lo, hi = int(max(cuts[-1] + 1, guess - window)), int(min(stop - 1, guess + window))
        cuts.append(lo + int(np.argmin(profile[lo : hi + 1])) if hi >= lo else int(guess))
    cuts.append(stop)
    return list(zip(cuts[:-1], cuts[1:]))


def rods_from_chains(field, points, point_chain, diameter_px, length_px=None, min_length_px=0.0):
    """Cut each chain's line into rods and measure them.

    Parameters
    ----------
    field : rodvision.ridges.RidgeField
        The ridge filter output (its ``strength`` is sampled along the lines).
    points : dict of numpy.ndarray
        Ridge points (see :func:`rodvision.ridges.ridge_points`).
    point_chain : numpy.ndarray
        Chain label of each point (-1: none).
    diameter_px : float
        Rod diameter.
    length_px : float or None
        Length prior (tip to tip). None: runs are not cut by length.
    min_length_px : float
        Chains too short to hold a rod this long are skipped.

    Returns
    -------
    pandas.DataFrame
        ``x_px``, ``y_px`` (midpoint of the run), ``angle_deg``, ``length_px`` (run plus both
        end insets), ``strength`` (median ridge strength along the run), ``fill`` (fraction of
        the run above half its plateau strength), ``line_level`` (median brightness of the
        smoothed, illumination-normalised image along the run), ``residual_px`` (rms distance of its ridge
        points from the line), ``n_points``.
    """
    keep = point_chain >= 0
    pts = {name: values[keep] for name, values in points.items()}
    chain = point_chain[keep]
    n_chains = int(chain.max()) + 1 if chain.size else 0
    columns = ["x_px", "y_px", "angle_deg", "length_px", "strength", "fill", "line_level", "residual_px", "n_points"]
    if n_chains == 0:
        return pd.DataFrame(columns=columns, dtype=float)
    mx, my, ux, uy = fit_lines(pts, chain, n_chains)
    along = (pts["x_px"] - mx[chain]) * ux[chain] + (pts["y_px"] - my[chain]) * uy[chain]
    across = -(pts["x_px"] - mx[chain]) * uy[chain] + (pts["y_px"] - my[chain]) * ux[chain]
    s_min = np.full(n_chains, np.inf)
    s_max = np.full(n_chains, -np.inf)
    np.minimum.at(s_min, chain, along)
    np.maximum.at(s_max, chain, along)
    margin = 1.5 * diameter_px
    inset_px = LINE_END_INSET_D * diameter_px + LINE_END_INSET_PX
    run_prior = None if length_px is None else (length_px - 2.0 * inset_px) / PROFILE_STEP_PX
    order = np.argsort(chain, kind="stable")
    bounds = np.searchsorted(chain[order], np.arange(n_chains + 1))
    rows = []
    long_enough = (s_max - s_min) + 2.0 * margin + 2.0 * inset_px >= min_length_px
    for c in np.flatnonzero(long_enough):
        s = np.arange(s_min[c] - margin, s_max[c] + margin + PROFILE_STEP_PX, PROFILE_STEP_PX)
        at = [my[c] + s * uy[c], mx[c] + s * ux[c]]
        profile = map_coordinates(field.strength, at, order=1, mode="constant")
        brightness = map_coordinates(field.smoothed, at, order=1, mode="nearest")
        inner = (s >= s_min[c]) & (s <= s_max[c])
        plateau = float(np.percentile(profile[inner], 75)) if inner.any() else 0.0
        if plateau <= 0:
            continue
        level = 0.5 * plateau
        starts, stops = _runs_above(profile, level)
        mine = order[bounds[c] : bounds[c + 1]]
        for start, stop in zip(starts, stops):
            for a, b in _split_long_run(profile, start, stop, run_prior):
                first = _crossing(profile, a, a - 1, level) if a > 0 else float(a)
                last = _crossing(profile, b - 1, b, level) if b < len(profile) else float(b - 1)
                s_first, s_last = s[0] + first * PROFILE_STEP_PX, s[0] + last * PROFILE_STEP_PX
                on_run = mine[(along[mine] >= s_first) & (along[mine] <= s_last)]
                if on_run.size < 2:
                    continue
                rows.append(_measure_run(pts, on_run, s_first, s_last, mx[c], my[c], ux[c], uy[c],
                                         profile[a:b], brightness[a:b], level, inset_px))
    return pd.DataFrame(rows, columns=columns)


def _measure_run(pts, on_run, s_first, s_last, mx, my, ux, uy, run_profile, run_brightness, level, inset_px):
    """One rod from one run: its own line fit, the run's midpoint on it, and its figures."""
    x, y, w = pts["x_px"][on_run], pts["y_px"][on_run], pts["strength"][on_run].astype(float)
    if on_run.size >= 3:
        fx, fy, fux, fuy = (v[0] for v in fit_lines({"x_px": x, "y_px": y, "strength": w}, np.zeros(on_run.size, np.int64), 1))
        if fux * ux + fuy * uy < 0:
            fux, fuy = -fux, -fuy
    else:
        fx, fy, fux, fuy = np.average(x, weights=w), np.average(y, weights=w), ux, uy
    # The run's ends, found on the chain's line, projected onto the rod's own fitted line.
    mid_chain = 0.5 * (s_first + s_last)
    cx, cy = mx + mid_chain * ux, my + mid_chain * uy
    t = (cx - fx) * fux + (cy - fy) * fuy
    residual = np.sqrt(np.mean(((x - fx) * fuy - (y - fy) * fux) ** 2))
    return (
        fx + t * fux,
        fy + t * fuy,
        float(_angle_as_seen_deg(fux, fuy)),
        (s_last - s_first) + 2.0 * inset_px,
        float(np.median(run_profile)),
        float(np.mean(run_profile >= level)),
        float(np.median(run_brightness)),
        residual,
        on_run.size,
    )
