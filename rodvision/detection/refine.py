"""From straight ridge segments to rods: chain collinear fragments, cut at the rods' ends, fit.

A rod's bright line fades in over about one diameter from each cut end, and the ridge strength
along it reaches half its plateau ``LINE_END_INSET_D`` diameters plus ``LINE_END_INSET_PX``
pixels inside each tip (measured on rods rendered by :mod:`rodsim.render` at 5 to 12 px/D; a
camera whose line fades otherwise may need other values). Segments that lie on one line with small gaps
are chained; along each chain the ridge strength (where the line has dark rims beside it) is
sampled, smoothed, and cut into *runs* where it stays above half its plateau, so that two rods
lying end to end (whose lines both fade at the joint) come apart. Short runs of one thin rod's
line are joined while together they stay within the length prior; a run much longer than the
prior is cut into rods of about that length at the weakest points of the line.
"""

import numpy as np
import pandas as pd
from scipy.ndimage import gaussian_filter1d
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from rodsim.jit import kernel
from rodvision.detection.order_stats import median_in_place, percentile_in_place
from rodvision.detection.ridges import sample_bilinear
from rodvision.detection.segments import _angle_as_seen_deg, bucket_order, fit_lines, line_geometry

#: Where the ridge strength along a rod reaches half its plateau, inside each tip:
#: ``LINE_END_INSET_D * D + LINE_END_INSET_PX``.
LINE_END_INSET_D = 0.425
LINE_END_INSET_PX = 0.65
#: Chaining: largest angle between two fragments of one line, degrees.
CHAIN_ANGLE_TOL_DEG = 4.0
#: Chaining: largest lateral offset between two fragments of one line, in diameters.
CHAIN_OFFSET_TOL_D = 0.35
#: Chaining: largest gap between the ends of two fragments of one line, in diameters.
CHAIN_GAP_D = 2.5
#: Fragments (shorter than ``FRAGMENT_FRACTION`` of one rod's line) along one line closer than
#: ``JOIN_GAP_D`` diameters are joined if together they are no longer than ``JOIN_MAX_FRACTION``
#: of one rod's line.
JOIN_GAP_D = 1.5
JOIN_MAX_FRACTION = 1.1
FRAGMENT_FRACTION = 0.85
#: Profile sampling step along a line, pixels.
PROFILE_STEP_PX = 0.5
#: Along a line, a point counts as flanked by dark rims unless a flank is brighter than it by
#: more than this (a weak line under blur is barely brighter than its rims).
FLANK_TOLERANCE = 0.05
#: Fewest empty samples between the profiles of two lines in one array; more where the smoothing
#: reaches farther (:func:`_profile_gap`), so that it never mixes two lines.
PROFILE_GAP = 32
#: The profile is smoothed along the line (Gaussian sigma, diameters) so that noise does not cut
#: it; the fade at a joint of two rods end to end is wider and survives.
PROFILE_SMOOTHING_D = 0.25


def chain_segments(segments, diameter_px, keep_side_by_side_apart=True):
    """Label segments by the straight line they belong to (collinear fragments share a label).

    Segments whose ends lie close together on one line are linked (:func:`_collinear_links`),
    the closest ends first, and linked segments join one chain unless the chain would then hold
    two segments side by side (:func:`_side_by_side_pairs`): short bits of line at a rod's tip
    can link its line with a parallel one beside it (the seam along a neighbour it touches, a
    slit, a wall's edge), and one line fitted to both would leave the rod partway along. With
    ``keep_side_by_side_apart`` false, linked segments chain as they connect.

    Parameters
    ----------
    segments : pandas.DataFrame
        From :func:`rodvision.detection.segments.fit_segments`.
    diameter_px : float
        Rod diameter.
    keep_side_by_side_apart : bool
        Skip links that would chain two segments lying side by side (see above).

    Returns
    -------
    numpy.ndarray
        Chain label of each segment.
    """
    n = len(segments)
    if n == 0:
        return np.zeros(0, np.int64)
    lines = line_geometry(segments, "extent_px")
    i, j, gap = _collinear_links(*lines, diameter_px)
    if len(i) == 0:
        return np.arange(n)
    graph = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
    reach = connected_components(graph, directed=False)[1]  # chains can only be parts of these
    order = np.argsort(gap, kind="stable")
    apart = _side_by_side_pairs(*lines, reach, diameter_px) if keep_side_by_side_apart else {}
    return _join_chains(n, i[order], j[order], apart)


@kernel
def _cells_of(px, py, cell_px):
    """Grid cell of each point (cells ``cell_px`` wide) as a key, ordered row by row with a free
    column each side; the points' order by key, each key's first place in that order, and the
    grid's width in cells."""
    x_min, y_min = np.inf, np.inf
    for k in range(px.size):
        x_min, y_min = min(x_min, px[k]), min(y_min, py[k])
    cx, cy = np.empty(px.size, np.int64), np.empty(px.size, np.int64)
    width, height = 3, 2
    for k in range(px.size):
        cx[k] = np.floor((px[k] - x_min) / cell_px)
        cy[k] = np.floor((py[k] - y_min) / cell_px)
        width, height = max(width, cx[k] + 3), max(height, cy[k] + 2)
    key = np.empty(px.size, np.int64)
    for k in range(px.size):
        key[k] = cy[k] * width + cx[k] + 1
    order, start = bucket_order(key, height * width + 1)  # stable: each cell's points keep their order
    return key, order, start[:-1], width


@kernel
def _near_end_pair_keys(x, y, ux, uy, half, reach_px):
    """Keys ``i * n + j`` (``i < j``, repeated where several of their ends are near) of the
    segment pairs with an end of one within ``reach_px`` of an end of the other, found cell by
    cell of a grid ``reach_px`` wide."""
    n = len(x)
    # The ends of the segments, first ends then second ends (loops: cheaper to compile than
    # array expressions, np.concatenate and fancy indexing).
    end_x, end_y = np.empty(2 * n), np.empty(2 * n)
    for k in range(n):
        end_x[k], end_y[k] = x[k] - half[k] * ux[k], y[k] - half[k] * uy[k]
        end_x[n + k], end_y[n + k] = x[k] + half[k] * ux[k], y[k] + half[k] * uy[k]
    # Cells a hair wider than the reach: rounding never puts two ends within reach two cells apart.
    key, order, first, width = _cells_of(end_x, end_y, reach_px * (1.0 + 1e-9))
    # The ends in the order of their cells.
    px, py, segment = np.empty(2 * n), np.empty(2 * n), np.empty(2 * n, np.int64)
    for p in range(2 * n):
        px[p], py[p], segment[p] = end_x[order[p]], end_y[order[p]], order[p] % n
    reach2 = reach_px * reach_px
    keys = np.empty(2 * n + 16, np.int64)  # doubled when full (an array: a list costs more to compile)
    n_keys = 0
    for p in range(2 * n):
        # Each pair of ends once: the rest of this cell and the next, and the three cells of the next row.
        cell = key[order[p]]
        for start, stop in ((p + 1, first[cell + 2]), (first[cell + width - 1], first[cell + width + 2])):
            for q in range(start, stop):
                if segment[q] == segment[p] or (px[q] - px[p]) ** 2 + (py[q] - py[p]) ** 2 > reach2:
                    continue
                if n_keys == keys.size:
                    grown = np.empty(2 * keys.size, np.int64)
                    for k in range(n_keys):
                        grown[k] = keys[k]
                    keys = grown
                keys[n_keys] = min(segment[p], segment[q]) * n + max(segment[p], segment[q])
                n_keys += 1
    return keys[:n_keys]


def _pairs_geometry(x, y, ux, uy, half, i, j, cos_tol):
    """For each pair of segments ``i[k]``, ``j[k]``: whether they lie on one line (the cosine of
    the angle between them at least ``cos_tol``; each centre's offset from the other's line
    returned as the larger one, in pixels), and the gap between their ends along ``i[k]``."""
    cos_between = np.abs(ux[i] * ux[j] + uy[i] * uy[j])
    dx, dy = x[j] - x[i], y[j] - y[i]
    lateral = np.maximum(np.abs(-dx * uy[i] + dy * ux[i]), np.abs(-dx * uy[j] + dy * ux[j]))
    gap = np.abs(dx * ux[i] + dy * uy[i]) - half[i] - half[j]
    return cos_between >= cos_tol, lateral, gap


def _chain_cos_tol():
    """Cosine of ``CHAIN_ANGLE_TOL_DEG``: the smallest between two fragments of one line."""
    return np.cos(np.deg2rad(CHAIN_ANGLE_TOL_DEG))


def _collinear_links(x, y, ux, uy, half, diameter_px):
    """Pairs ``i < j`` of segments that are fragments of one line (an end of one within
    ``CHAIN_GAP_D + 0.5`` diameters of an end of the other, on one line, overlapping by at most
    half a diameter), in the order of ``i * n + j``, and the gap between their ends (pixels)."""
    n = len(x)
    keys = np.unique(_near_end_pair_keys(x, y, ux, uy, half, (CHAIN_GAP_D + 0.5) * diameter_px))
    i, j = keys // n, keys % n
    aligned, lateral, gap = _pairs_geometry(x, y, ux, uy, half, i, j, _chain_cos_tol())
    linked = (aligned & (lateral <= CHAIN_OFFSET_TOL_D * diameter_px)
              & (gap >= -0.5 * diameter_px) & (gap <= CHAIN_GAP_D * diameter_px))
    return i[linked], j[linked], gap[linked]


def _side_by_side_pairs(x, y, ux, uy, half, reach, diameter_px):
    """Pairs of segments of one group of ``reach`` (linked through any path) and within
    ``2 * (longest half) + D`` of each other that cannot lie in one chain: overlapping along by
    more than half a diameter, but not on one line (see :func:`_pairs_geometry`). Returns, per
    segment, the set of those it pairs with."""
    grouped = np.flatnonzero(np.bincount(reach)[reach] > 1)
    radius_px = 2.0 * half[grouped].max() + diameter_px
    # Each group on its own plane, planes farther apart than the radius: pairs within a group only.
    planes = reach[grouped] * (2.0 * radius_px)
    pairs = cKDTree(np.column_stack([x[grouped], y[grouped], planes])).query_pairs(radius_px, output_type="ndarray")
    i, j = grouped[pairs[:, 0]], grouped[pairs[:, 1]]
    aligned, lateral, gap = _pairs_geometry(x, y, ux, uy, half, i, j, _chain_cos_tol())
    side_by_side = (gap < -0.5 * diameter_px) & ~(aligned & (lateral <= CHAIN_OFFSET_TOL_D * diameter_px))
    apart = {}
    for a, b in zip(i[side_by_side].tolist(), j[side_by_side].tolist()):
        apart.setdefault(a, set()).add(b)
        apart.setdefault(b, set()).add(a)
    return apart


def _join_chains(n, i, j, apart):
    """Chain labels of ``n`` segments joined along the links ``i``, ``j`` in their order, a link
    being skipped where it would put two segments of ``apart`` (per segment, the set of those it
    must not share a chain with) into one chain."""
    label = np.arange(n)
    # The segments of each chain of several (a segment alone is the chain of its own label): a
    # list per segment would cost more than the joins on photos with few links.
    members = {}
    for a, b in zip(i.tolist(), j.tolist()):
        la, lb = int(label[a]), int(label[b])
        if len(members.get(la, (la,))) < len(members.get(lb, (lb,))):
            la, lb = lb, la
        joined = members.get(lb, [lb])
        if la == lb or any(label[q] == la for p in joined for q in apart.get(p, ())):
            continue
        label[joined] = la
        members.setdefault(la, [la]).extend(joined)  # the larger chain grows in place
        members.pop(lb, None)
    return np.unique(label, return_inverse=True)[1]


@kernel
def _cut_runs(profile, first_sample, stop_sample, inner_first, inner_stop, run_prior, window, max_gap):
    """Cut each chain's profile into runs above half its plateau, join runs of one rod, and
    split runs of several rods lying end to end, by the length prior.

    Chain ``c`` owns samples ``first_sample[c]:stop_sample[c]`` of ``profile``; its plateau is the
    75th percentile over ``inner_first[c]:inner_stop[c]``. ``run_prior`` (samples; 0: none) is
    the line length of one rod. Consecutive fragments (each shorter than ``FRAGMENT_FRACTION`` of
    the prior) closer than ``max_gap`` samples are joined while together they stay within
    ``JOIN_MAX_FRACTION`` of the prior (a thin rod's line, seen on few pixels, can come and go
    along its length). A run of ``k`` priors is cut into ``k`` rods at
    the profile's weakest points within ``window`` samples of the even cuts.

    Returns
    -------
    chain, a, b : int arrays
        Chain and sample range ``a:b`` of each run.
    first, last, level : float arrays
        Sub-sample positions where the run crosses ``level`` (half the plateau) at each end.
    """
    n_max = profile.size
    out_chain = np.empty(n_max, np.int64)
    out_a = np.empty(n_max, np.int64)
    out_b = np.empty(n_max, np.int64)
    out_first = np.empty(n_max)
    out_last = np.empty(n_max)
    out_level = np.empty(n_max)
    starts = np.empty(n_max, np.int64)
    stops = np.empty(n_max, np.int64)
    n = 0
    for c in range(first_sample.size):
        lo, hi = first_sample[c], stop_sample[c]
        if inner_stop[c] <= inner_first[c]:
            continue
        plateau = percentile_in_place(profile[inner_first[c]:inner_stop[c]].copy(), 75.0)
        if plateau <= 0.0:
            continue
        level = 0.5 * plateau
        # Runs above the level; each joined to the previous one if that keeps one rod's length.
        n_runs = 0
        k = lo
        while k < hi:
            if profile[k] < level:
                k += 1
                continue
            start = k
            while k < hi and profile[k] >= level:
                k += 1
            joins = (n_runs > 0 and run_prior > 0 and start - stops[n_runs - 1] <= max_gap
                     and stops[n_runs - 1] - starts[n_runs - 1] < FRAGMENT_FRACTION * run_prior
                     and k - start < FRAGMENT_FRACTION * run_prior
                     and k - starts[n_runs - 1] <= JOIN_MAX_FRACTION * run_prior)
            if joins:
                stops[n_runs - 1] = k
            else:
                starts[n_runs] = start
                stops[n_runs] = k
                n_runs += 1
        for m in range(n_runs):
            start, stop = starts[m], stops[m]
            pieces = 1
            if run_prior > 0:
                pieces = max(1, int(np.rint((stop - start) / run_prior)))  # as np.round (half to even), cheaper to compile
            cut = start
            for piece in range(pieces):
                if piece == pieces - 1:
                    nxt = stop
                else:
                    guess = start + (piece + 1) * (stop - start) / pieces
                    w_lo = max(cut + 1, int(guess - window))
                    w_hi = min(stop - 1, int(guess + window))
                    nxt = int(guess)
                    if w_hi >= w_lo:  # the first weakest point: np.argmin, as a loop cheaper to compile
                        nxt = w_lo
                        for m in range(w_lo + 1, w_hi + 1):
                            if profile[m] < profile[nxt]:
                                nxt = m
                out_chain[n] = c
                out_a[n] = cut
                out_b[n] = nxt
                out_first[n] = _crossing(profile, cut, cut - 1, level) if cut > lo and cut == start else float(cut)
                out_last[n] = _crossing(profile, nxt - 1, nxt, level) if nxt < hi and nxt == stop else float(nxt - 1)
                out_level[n] = level
                n += 1
                cut = nxt
    return out_chain[:n], out_a[:n], out_b[:n], out_first[:n], out_last[:n], out_level[:n]


@kernel
def _crossing(profile, inside, outside, level):
    """Sub-sample position between indices ``inside`` and ``outside`` where the profile crosses ``level``."""
    a, b = profile[inside], profile[outside]
    fraction = 0.5
    if a != b:
        fraction = min(max((a - level) / (a - b), 0.0), 1.0)
    return inside + fraction * (outside - inside)


@kernel
def _run_measures(profile, brightness, a, b, level):
    """Per run ``k`` (samples ``a[k]:b[k]``): the median of ``profile`` and of ``brightness``
    over it, and the fraction of its ``profile`` samples at or above ``level[k]`` (one kernel,
    not three: each costs its compiling)."""
    strength, fill, line_level = np.empty(a.size), np.empty(a.size), np.empty(a.size)
    for k in range(a.size):
        strength[k] = median_in_place(profile[a[k]:b[k]].copy())
        line_level[k] = median_in_place(brightness[a[k]:b[k]].copy())
        n_above = 0
        for m in range(a[k], b[k]):
            n_above += profile[m] >= level[k]
        fill[k] = n_above / (b[k] - a[k]) if b[k] > a[k] else np.nan  # as np.mean
    return strength, fill, line_level


@kernel
def _positions_along(x, y, chain, mx, my, ux, uy):
    """Each point's position along its chain's line (centre ``mx``, ``my``, direction ``ux``,
    ``uy``), and per chain the least and greatest of them (infinite for a chain without points)."""
    along = np.empty(x.size)
    s_min, s_max = np.empty(mx.size), np.empty(mx.size)  # and fills: np.full compiles two functions more
    s_min[:], s_max[:] = np.inf, -np.inf
    for k in range(x.size):
        c = chain[k]
        along[k] = (x[k] - mx[c]) * ux[c] + (y[k] - my[c]) * uy[c]
        s_min[c] = min(s_min[c], along[k])
        s_max[c] = max(s_max[c], along[k])
    return along, s_min, s_max


@kernel
def _point_runs(chain, along, run_chain, s_first, s_last, n_chains):
    """The run of each point's chain that covers the point's position ``along`` the chain's
    line, from the run's first position ``s_first`` to its last ``s_last``, both included (-1:
    none), and the number of points of each run. The runs are in order of ``run_chain``, and of
    position along each chain (as :func:`_cut_runs` gives them), and those of one chain do not
    overlap."""
    # np.empty and fills: np.zeros and np.full compile functions of their own. Chain c's runs:
    # first_run[c]:first_run[c + 1].
    first_run = np.empty(n_chains + 1, np.int64)
    first_run[:] = 0
    for c in run_chain:
        first_run[c + 1] += 1
    for c in range(n_chains):
        first_run[c + 1] += first_run[c]
    point_run = np.empty(chain.size, np.int64)
    point_run[:] = -1
    n_points = np.empty(run_chain.size, np.int64)
    n_points[:] = 0
    for k in range(chain.size):
        lo, hi = first_run[chain[k]], first_run[chain[k] + 1]
        while lo < hi:  # bisect for the chain's last run starting at or before the point
            middle = (lo + hi) // 2
            if s_first[middle] <= along[k]:
                lo = middle + 1
            else:
                hi = middle
        run = lo - 1
        if run >= first_run[chain[k]] and along[k] <= s_last[run]:
            point_run[k] = run
            n_points[run] += 1
    return point_run, n_points


def _squared_distances(x, y, point_run, mx, my, ux, uy):
    """Per run, the sum of the squared distances of its points (``point_run``; -1: none) from
    its line (centre ``mx``, ``my``, direction ``ux``, ``uy``), in the order of the points."""
    on_run = point_run >= 0
    r = point_run[on_run]
    distance = (x[on_run] - mx[r]) * uy[r] - (y[on_run] - my[r]) * ux[r]
    return np.bincount(r, distance * distance, mx.size)


@kernel
def _sample_positions(mx, my, ux, uy, s_start, n_samples, flank_px):
    """Where :func:`_line_profiles` samples: along each line (centre ``mx``, ``my``, direction
    ``ux``, ``uy``) from ``s_start`` in ``n_samples`` steps of ``PROFILE_STEP_PX``, on the line
    and ``flank_px`` to either side of it (rows 0, 1, 2: offsets 0, -``flank_px``, ``flank_px``
    along the normal (-uy, ux)); pixel positions ``x``, ``y`` (float32, three rows)."""
    n_total = 0
    for line in range(n_samples.size):  # a loop, not n_samples.sum(): cheaper to compile
        n_total += n_samples[line]
    x = np.empty((3, n_total), np.float32)
    y = np.empty((3, n_total), np.float32)
    k = 0
    for line in range(n_samples.size):
        for offset in range(n_samples[line]):
            s = s_start[line] + offset * PROFILE_STEP_PX
            on_x, on_y = mx[line] + s * ux[line], my[line] + s * uy[line]
            for row, step in enumerate((0.0, -flank_px, flank_px)):
                x[row, k] = on_x + step * -uy[line]
                y[row, k] = on_y + step * ux[line]
            k += 1
    return x, y


@kernel
def _spread_profiles(centre, flanks, strength, n_samples, first, total):
    """The strength (where ``centre`` is flanked, see :func:`_line_profiles`; else 0) and
    brightness of each line's samples, spread out to the line's place from ``first`` in arrays
    ``total`` long, zero between the lines."""
    profile = np.empty(total)
    profile[:] = 0
    brightness = np.empty(total)
    brightness[:] = 0
    tolerance = np.float32(FLANK_TOLERANCE)
    k = 0
    for line in range(n_samples.size):
        for offset in range(n_samples[line]):
            if centre[k] > max(flanks[0, k], flanks[1, k]) - tolerance:
                profile[first[line] + offset] = strength[k]
            brightness[first[line] + offset] = centre[k]
            k += 1
    return profile, brightness


def _profile_gap(smoothing):
    """Empty samples between two lines' profiles: ``PROFILE_GAP``, or the reach of
    ``scipy.ndimage.gaussian_filter1d`` of sigma ``smoothing`` samples (4 sigma, rounded) where
    that is larger (rods over 16 px wide on the filter's grid)."""
    return max(PROFILE_GAP, int(4.0 * smoothing + 0.5))


def _line_profiles(field, mx, my, ux, uy, s_start, n_samples, flank_px, smoothing):
    """Line strength and brightness sampled along many lines at once.

    The strength is the ridge strength where the smoothed photo is brighter there than
    ``flank_px`` to both sides (less ``FLANK_TOLERANCE``), else 0: just beyond a rod's tip the
    ridge filter still answers the rod's dark end, but nothing there is flanked by darker rims.
    Returns the concatenated strength (smoothed along each line), brightness, and each line's
    first sample.
    """
    gap = _profile_gap(smoothing)
    first = np.concatenate([[0], np.cumsum(n_samples + gap)])[:-1]
    total = int(first[-1] + n_samples[-1] + gap) if len(first) else 0
    x, y = _sample_positions(mx, my, ux, uy, s_start, n_samples, flank_px)
    smoothed = sample_bilinear(field.smoothed, x, y)
    strength = sample_bilinear(field.strength, x[0], y[0])
    profile, brightness = _spread_profiles(smoothed[0], smoothed[1:], strength, n_samples, first, total)
    return gaussian_filter1d(profile, smoothing, mode="constant"), brightness, first


def rods_from_chains(field, points, point_chain, diameter_px, length_px=None, min_length_px=0.0, flank_px=None):
    """Cut each chain's line into rods and measure them.

    Parameters
    ----------
    field : rodvision.detection.ridges.RidgeField
        The ridge filter output (sampled along the lines).
    points : dict of numpy.ndarray
        Ridge points (see :func:`rodvision.detection.ridges.ridge_points`).
    point_chain : numpy.ndarray
        Chain label of each point (-1: none).
    diameter_px : float
        Rod diameter.
    length_px : float or None
        Length prior (tip to tip). None: runs are not cut by length.
    min_length_px : float
        Chains too short to hold a rod this long are skipped.
    flank_px : float, optional
        Where the rims are looked for beside the line (default D/3).

    Returns
    -------
    pandas.DataFrame
        ``x_px``, ``y_px`` (midpoint of the run), ``angle_deg``, ``length_px`` (run plus both
        end insets), ``strength`` (median ridge strength along the run), ``fill`` (fraction of
        the run above half its chain's plateau), ``line_level`` (median brightness of the
        smoothed, illumination-normalised image along the run), ``residual_px`` (rms distance
        of its ridge points from its line), ``n_points`` and ``support`` (ridge points per pixel
        of run, on the filter's grid: about 1 or more for a continuous line).
    """
    columns = ["x_px", "y_px", "angle_deg", "length_px", "strength", "fill", "line_level", "residual_px", "n_points",
               "support"]
    keep = point_chain >= 0
    pts = {name: points[name][keep] for name in ("x_px", "y_px", "strength")}
    chain = point_chain[keep]
    n_chains = int(chain.max()) + 1 if chain.size else 0
    if n_chains == 0:
        return pd.DataFrame(columns=columns, dtype=float)
    mx, my, ux, uy = fit_lines(pts, chain, n_chains)
    along, s_min, s_max = _positions_along(pts["x_px"], pts["y_px"], chain, mx, my, ux, uy)
    margin = 1.5 * diameter_px
    inset_px = LINE_END_INSET_D * diameter_px + LINE_END_INSET_PX
    used = np.flatnonzero((s_max - s_min) + 2.0 * margin + 2.0 * inset_px >= min_length_px)
    if used.size == 0:
        return pd.DataFrame(columns=columns, dtype=float)
    s_start = s_min[used] - margin
    n_samples = (np.ceil((s_max[used] - s_min[used] + 2.0 * margin) / PROFILE_STEP_PX)).astype(np.int64) + 1
    profile, brightness, first = _line_profiles(
        field, mx[used], my[used], ux[used], uy[used], s_start, n_samples, flank_px or diameter_px / 3.0,
        PROFILE_SMOOTHING_D * diameter_px / PROFILE_STEP_PX,
    )
    margin_samples = int(round(margin / PROFILE_STEP_PX))
    run_prior = 0.0 if length_px is None else (length_px - 2.0 * inset_px) / PROFILE_STEP_PX
    run_line, a, b, run_first, run_last, level = _cut_runs(
        profile, first, first + n_samples, first + margin_samples, first + n_samples - margin_samples,
        run_prior, 0.25 * run_prior, JOIN_GAP_D * diameter_px / PROFILE_STEP_PX,
    )
    run_chain = used[run_line]
    s_first = s_start[run_line] + (run_first - first[run_line]) * PROFILE_STEP_PX
    s_last = s_start[run_line] + (run_last - first[run_line]) * PROFILE_STEP_PX
    point_run, n_points = _point_runs(chain, along, run_chain, s_first, s_last, n_chains)
    # Runs of fewer than 3 points are no rods: dropped here, the points' runs renumbered (the
    # last entry, -1, is that of points of no run).
    ok = n_points >= 3
    point_run = np.append(np.where(ok, np.cumsum(ok) - 1, -1), -1)[point_run]
    run_chain, a, b, level, s_first, s_last, n_points = (
        values[ok] for values in (run_chain, a, b, level, s_first, s_last, n_points))
    valid = point_run >= 0
    fx, fy, fux, fuy = fit_lines({name: pts[name][valid] for name in ("x_px", "y_px", "strength")}, point_run[valid], run_chain.size)
    flip = fux * ux[run_chain] + fuy * uy[run_chain] < 0
    fux, fuy = np.where(flip, -fux, fux), np.where(flip, -fuy, fuy)
    # The run's midpoint, found on the chain's line, projected onto the run's own line.
    mid = 0.5 * (s_first + s_last)
    cx, cy = mx[run_chain] + mid * ux[run_chain], my[run_chain] + mid * uy[run_chain]
    t = (cx - fx) * fux + (cy - fy) * fuy
    residual = np.sqrt(_squared_distances(pts["x_px"], pts["y_px"], point_run, fx, fy, fux, fuy) / n_points)
    strength, fill, line_level = _run_measures(profile, brightness, a, b, level)
    return pd.DataFrame({
        "x_px": fx + t * fux,
        "y_px": fy + t * fuy,
        "angle_deg": _angle_as_seen_deg(fux, fuy),
        "length_px": (s_last - s_first) + 2.0 * inset_px,
        "strength": strength,
        "fill": fill,
        "line_level": line_level,
        "residual_px": residual,
        "n_points": n_points,
        "support": n_points / np.maximum(s_last - s_first, 1.0),
    })
