"""Group ridge points into straight line segments and fit each by least squares.

Grouping is region growing (as in LSD's line-support regions): from the strongest free ridge
point, neighbouring points join a segment while their direction agrees with the segment's and
their sub-pixel centre lies close to the segment's fitted line. Where two rods touch at an angle
their ridges meet, but the direction test keeps them apart.
"""

import numpy as np
import pandas as pd

from rodsim.jit import inner_kernel, kernel
from rodsim.rodtable import normalize_angle_deg
from rodvision.detection.order_stats import median_in_place

#: Largest direction difference between a point and its segment, degrees.
DIRECTION_TOL_DEG = 20.0


@kernel
def _neighbours(rows, cols, shape, reach_px):
    """The other points within ``reach_px`` rows and columns of each point, row by row: those of
    point ``k`` are ``found[start[k]:start[k + 1]]`` (a compact list, faster to go through
    than a look-up image around every point).

    The points must be in raster order (by row, then column; no pixel twice), as
    :func:`rodvision.detection.ridges.ridge_points` gives them. Each point looks up only the half of its
    window that comes later in raster order (the rest of its row, the rows below): a point's
    neighbours are then those earlier points that found it, in the order they did, followed by
    the later ones it found.
    """
    height, width = shape
    n = rows.size
    for k in range(1, n):
        if rows[k] < rows[k - 1] or (rows[k] == rows[k - 1] and cols[k] <= cols[k - 1]):
            raise ValueError("ridge points not in raster order")
    index = np.empty((height, width), np.int32)  # and fills: np.full and np.zeros compile functions of their own
    index[:] = -1
    for k in range(n):
        index[rows[k], cols[k]] = k
    later = np.empty(n * (2 * reach_px * (reach_px + 1)), np.int32)  # pages never written cost nothing
    later_start = np.empty(n + 1, np.int64)  # point k's later neighbours: later[later_start[k]:later_start[k + 1]]
    later_start[:] = 0
    n_earlier = np.empty(n, np.int64)
    n_earlier[:] = 0
    m = np.int64(0)  # not the literal 0, for which numba would compile _note_later once more
    for k in range(n):
        for c in range(cols[k] + 1, min(cols[k] + reach_px + 1, width)):  # the rest of its row
            m = _note_later(index[rows[k], c], later, m, n_earlier)
        for r in range(rows[k] + 1, min(rows[k] + reach_px + 1, height)):  # the rows below
            for c in range(max(cols[k] - reach_px, 0), min(cols[k] + reach_px + 1, width)):
                m = _note_later(index[r, c], later, m, n_earlier)
        later_start[k + 1] = m
    start = np.empty(n + 1, np.int64)
    start[:] = 0
    for k in range(n):
        start[k + 1] = start[k] + n_earlier[k] + (later_start[k + 1] - later_start[k])
    found = np.empty(start[n], np.int32)
    earlier_placed = start[:-1].copy()
    for k in range(n):
        for i in range(later_start[k], later_start[k + 1]):
            found[earlier_placed[later[i]]] = k
            earlier_placed[later[i]] += 1
        for i in range(later_start[k], later_start[k + 1]):
            found[start[k] + n_earlier[k] + i - later_start[k]] = later[i]
    return start, found


@inner_kernel
def _note_later(j, later, m, n_earlier):
    """For :func:`_neighbours`: note point ``j`` (none if negative) at ``later[m]``, count one more
    earlier neighbour of it, and return where the next one goes."""
    if j < 0:
        return m
    later[m] = j
    n_earlier[j] += 1
    return m + 1


@kernel
def _grow_regions(rows, cols, x_px, y_px, dir_x, dir_y, order, shape, reach_px, max_offset_px, tol_rad, min_spread_px2):
    """Label ridge points by region growing; returns a segment label per point (-1: none).
    ``dir_x``, ``dir_y``: the unit direction of each point's line (either sign)."""
    start, found = _neighbours(rows, cols, shape, reach_px)
    n = rows.size
    label = np.empty(n, np.int64)
    label[:] = -1
    queue = np.empty(n, np.int64)
    n_labels = 0
    cos_tol = np.cos(tol_rad)
    # Each point's direction vector at twice its angle, computed once (a point is looked at by
    # all its neighbours); the same for either sign of the direction.
    double_x, double_y = np.empty(n), np.empty(n)
    for k in range(n):
        double_x[k] = dir_x[k] * dir_x[k] - dir_y[k] * dir_y[k]
        double_y[k] = 2.0 * dir_x[k] * dir_y[k]
    for seed in order:
        if label[seed] >= 0:
            continue
        label[seed] = n_labels
        head, tail = 0, 1
        queue[0] = seed
        # Running moments of the segment's points, and the sum of their doubled direction
        # vectors; the axis comes from the moments once the segment is a few pixels long.
        s0 = 1.0
        sx, sy = x_px[seed], y_px[seed]
        mean_x, mean_y = sx / s0, sy / s0
        sxx, syy, sxy = sx * sx, sy * sy, sx * sy
        c2, s2 = double_x[seed], double_y[seed]
        ux, uy = dir_x[seed], dir_y[seed]
        while head < tail:
            k = queue[head]
            head += 1
            for j in found[start[k]:start[k + 1]]:
                if label[j] >= 0:
                    continue
                if abs(dir_x[j] * ux + dir_y[j] * uy) < cos_tol:
                    continue
                offset = abs((x_px[j] - mean_x) * uy - (y_px[j] - mean_y) * ux)
                if offset > max_offset_px:
                    continue
                label[j] = n_labels
                queue[tail] = j
                tail += 1
                s0 += 1.0
                sx += x_px[j]
                sy += y_px[j]
                sxx += x_px[j] * x_px[j]
                syy += y_px[j] * y_px[j]
                sxy += x_px[j] * y_px[j]
                c2 += double_x[j]
                s2 += double_y[j]
                mean_x, mean_y = sx / s0, sy / s0
                cxx = sxx / s0 - mean_x**2
                cyy = syy / s0 - mean_y**2
                cxy = sxy / s0 - mean_x * mean_y
                if cxx + cyy > min_spread_px2:
                    ux, uy = _half_angle(cxx - cyy, 2.0 * cxy)
                else:
                    ux, uy = _half_angle(c2, s2)
        n_labels += 1
    return label


@kernel
def _half_angle(a, b):
    """A unit vector (either sign) at half the angle of the vector (``a``, ``b``), that is
    along ``atan2(b, a) / 2``, by the half-angle formulas (two square roots instead of
    ``atan2``, ``cos`` and ``sin``); (1, 0) for the zero vector. Of the two vectors along the
    half angle, (a + r, b) and (b, r - a) (r the length of (a, b)), the one without
    cancellation."""
    r = np.sqrt(a * a + b * b)
    x, y = (a + r, b) if a >= 0.0 else (b, r - a)
    norm = np.sqrt(x * x + y * y)
    if norm == 0.0:
        return 1.0, 0.0
    return x / norm, y / norm


def group_ridge_points(points, shape, diameter_px):
    """Label ridge points by the straight segment they belong to.

    Parameters
    ----------
    points : dict of numpy.ndarray
        As returned by :func:`rodvision.detection.ridges.ridge_points` (``row``, ``col``, in raster
        order, ``x_px``, ``y_px``, ``normal_x``, ``normal_y``, ``strength``).
    shape : tuple of int
        Image shape.
    diameter_px : float
        Rod diameter; sets how far from its line a point may lie and how far apart points of one
        segment may be.

    Returns
    -------
    numpy.ndarray
        Segment label of each point.
    """
    order = _strongest_first(points["strength"])
    reach_px = 1 if diameter_px < 6 else 2
    max_offset_px = max(0.8, 0.15 * diameter_px)
    # The line runs across its normal.
    nx, ny = points["normal_x"].astype(np.float64), points["normal_y"].astype(np.float64)
    norm = np.hypot(nx, ny)
    return _grow_regions(
        points["row"].astype(np.int64, copy=False),
        points["col"].astype(np.int64, copy=False),
        points["x_px"].astype(np.float64, copy=False),
        points["y_px"].astype(np.float64, copy=False),
        -ny / norm,
        nx / norm,
        order,
        tuple(int(v) for v in shape),
        reach_px,
        max_offset_px,
        np.deg2rad(DIRECTION_TOL_DEG),
        max(4.0, diameter_px**2 / 4.0),
    )


def _strongest_first(strength):
    """Indices of the float32 values ``strength`` (no NaN) from the largest down, ties in index
    order: ``np.argsort(-strength, kind="stable")``, as one sort of distinct 64-bit keys (the
    value's :func:`_rising_bits` flipped, above the index; several times faster than the stable
    sort of floats)."""
    key = ((_rising_bits(strength) ^ 0xFFFFFFFF) << 32) | np.arange(np.size(strength), dtype=np.uint64)
    key.sort()
    return (key & 0xFFFFFFFF).astype(np.int64)


def _rising_bits(values):
    """Keys (uint64, below 2**32) that rise with the float32 ``values`` (no NaN; -0 taken as +0):
    the IEEE bits, with the sign bit set for a positive value and every bit flipped for a
    negative one."""
    bits = (np.asarray(values, np.float32) + np.float32(0.0)).view(np.uint32).astype(np.uint64)
    return np.where(bits >> 31, bits ^ 0xFFFFFFFF, bits | 0x80000000)


def line_geometry(table, length_column):
    """The lines of a table of segments or rods: centres ``x``, ``y``, unit directions ``ux``,
    ``uy`` (pixel axes, y down) and half-lengths (half of ``length_column``), each an array."""
    theta = np.deg2rad(table["angle_deg"].to_numpy())
    return (table["x_px"].to_numpy(), table["y_px"].to_numpy(), np.cos(theta), -np.sin(theta),
            0.5 * table[length_column].to_numpy())


def fit_lines(points, label, n_labels):
    """Weighted total-least-squares line through each labelled group of points.

    Parameters
    ----------
    points : dict of numpy.ndarray
        ``x_px``, ``y_px`` and ``strength`` (the weight) of each point.
    label : numpy.ndarray of int
        Group of each point, in ``0 .. n_labels - 1``.
    n_labels : int
        Number of groups.

    Returns
    -------
    tuple of numpy.ndarray
        Weighted centroid ``mx``, ``my`` and unit axis direction ``ux``, ``uy`` (pixel axes,
        y down) per group (0 and the x axis for an empty group).
    """
    mx, my, cxx, cyy, cxy = _weighted_moments(np.asarray(label), points["strength"].astype(np.float64),
                                              np.asarray(points["x_px"], np.float64),
                                              np.asarray(points["y_px"], np.float64), n_labels)
    theta = 0.5 * np.arctan2(2.0 * cxy, cxx - cyy)
    return mx, my, np.cos(theta), np.sin(theta)


def _weighted_moments(label, w, x, y, n_labels):
    """For :func:`fit_lines`: per group, the weighted centroid and the weighted second moments
    about it (``cxx``, ``cyy``, ``cxy``, not normalised), each sum taken in the order of the
    points (by ``np.bincount``); an empty or weightless group has weight 1."""
    if label.size and (label.min() < 0 or label.max() >= n_labels):
        raise ValueError("label out of range")
    weight = np.bincount(label, w, n_labels)
    weight[~(weight > 0)] = 1.0
    mx, my = np.bincount(label, w * x, n_labels) / weight, np.bincount(label, w * y, n_labels) / weight
    dx, dy = x - mx[label], y - my[label]
    return (mx, my, np.bincount(label, w * dx * dx, n_labels), np.bincount(label, w * dy * dy, n_labels),
            np.bincount(label, w * dx * dy, n_labels))


def fit_segments(points, label, min_points=3):
    """Fit a straight line to each labelled group of points, weighted by ridge strength.

    Returns
    -------
    pandas.DataFrame
        One row a segment: ``label`` (as in ``label``), ``x_px``, ``y_px`` (midpoint of the points' extent along the fitted
        axis, not their centroid), ``angle_deg``, ``extent_px`` (span of the points along the
        axis), ``n_points``, ``residual_px`` (rms distance of the points from the line),
        ``strength`` (median ridge strength).
    """
    keep = label >= 0
    label = label[keep]
    kept = {name: points[name][keep] for name in ("x_px", "y_px", "strength")}
    n_labels = int(label.max()) + 1 if label.size else 0
    count = np.bincount(label, minlength=n_labels)
    mx, my, ux, uy = fit_lines(kept, label, n_labels)
    s_min, s_max, across_sq = _spread_about_lines(label, kept["x_px"], kept["y_px"], mx, my, ux, uy)
    residual = np.sqrt(across_sq / np.maximum(count, 1))
    strength = _group_medians(label, kept["strength"].astype(float), n_labels)
    mid = 0.5 * (s_min + s_max)
    table = pd.DataFrame(
        {
            "label": np.arange(n_labels),
            "x_px": mx + mid * ux,
            "y_px": my + mid * uy,
            "angle_deg": _angle_as_seen_deg(ux, uy),
            "extent_px": s_max - s_min,
            "n_points": count,
            "residual_px": residual,
            "strength": strength,
        }
    )
    return table[table["n_points"] >= min_points].reset_index(drop=True)


def _spread_about_lines(label, x, y, mx, my, ux, uy):
    """For :func:`fit_segments`: per group (``label``: the group of each point), the least and
    greatest position of its points along its line (through ``mx``, ``my``, along ``ux``,
    ``uy``; inf and -inf for an empty group) and the sum of their squared distances from it
    (in the order of the points)."""
    dx, dy = x - mx[label], y - my[label]
    along = dx * ux[label] + dy * uy[label]
    across = -dx * uy[label] + dy * ux[label]
    s_min, s_max = np.full(mx.size, np.inf), np.full(mx.size, -np.inf)
    np.minimum.at(s_min, label, along)
    np.maximum.at(s_max, label, along)
    return s_min, s_max, np.bincount(label, across * across, mx.size)


@kernel
def _group_medians(label, values, n_labels):
    """The median of the values (float64, no NaN) of each group ``0 .. n_labels - 1``
    (``label``: the group of each value), as ``np.median`` gives it; NaN for an empty group."""
    order, start = bucket_order(label, n_labels)
    by_group = values[order]  # the values, group after group
    medians = np.empty(n_labels)
    medians[:] = np.nan
    for g in range(n_labels):
        if start[g + 1] > start[g]:
            medians[g] = median_in_place(by_group[start[g]:start[g + 1]])
    return medians


@kernel
def bucket_order(key, n_keys):
    """The indices of ``key`` (integers in ``0 .. n_keys - 1``) ordered by key, each key's in
    their own order (a stable counting sort), and where each key's run starts in that order
    (``n_keys + 1`` entries, the last the number of keys)."""
    start = np.empty(n_keys + 1, np.int64)
    start[:] = 0
    for k in key:
        start[k + 1] += 1
    for k in range(n_keys):  # a loop, not np.cumsum: cheaper to compile
        start[k + 1] += start[k]
    order = np.empty(key.size, np.int64)
    place = start[:-1].copy()
    for i in range(key.size):
        order[place[key[i]]] = i
        place[key[i]] += 1
    return order, start


def _angle_as_seen_deg(ux, uy):
    """Angle as seen, in (-90, 90], of pixel-axis direction vectors (y down)."""
    return normalize_angle_deg(np.rad2deg(np.arctan2(-np.asarray(uy), np.asarray(ux))))
