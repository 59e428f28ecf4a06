"""Overlap resolution: among candidate lines that would make overlapping rods, keep the best.

Rods do not overlap, so two lines that cross, or run side by side closer than a rod is wide, cannot
both be rods. Lines are ranked by score times the rank of the look that saw them; in every clash the
lower one goes. With a length prior, a rod seen twice keeps the longer ends, a line seen off a rod's
axis beside a sharper one is moved to one diameter from it, and a line on the seam between two rods
side by side is replaced by the two rods' lines.
"""

import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from rodvision.detection import refine, segments
from rodvision.detection.levels import MAX_LINE_LEVEL, MIN_LINE_LEVEL


#: Two lines of one rod (see :func:`_take_longer_ends`) lie within this many diameters and
#: degrees of each other, and together no longer than this fraction of the length prior.
DUPLICATE_OFFSET_D = 0.35
DUPLICATE_ANGLE_DEG = 3.0
DUPLICATE_MAX_FRACTION = 1.1
#: Two parallel lines closer than this (diameters) cannot both be rods' lines.
EXCLUSION_D = 0.8
#: Two lines crossing this many diameters inside both their ends cannot both be rods.
CROSS_INSET_D = 1.0
#: In the overlap exclusion, a line found on each look at the photo ranks as if its score were
#: multiplied by this: the plain look measures most sharply, the look at the dark rod bodies
#: least (see :func:`_views`).
LOOK_RANK = {"plain": 1.0, "along": 0.5, "body": 0.25}
#: A line of the dark bodies that a sharper line this many diameters or more beside it drops
#: is moved to one diameter from that line (see :func:`_move_beside`).
BESIDE_MIN_D = 0.4
#: A line of the dark bodies is the seam between two rods side by side when the photo half a
#: diameter to either side of it (their axes) is brighter than along it by this much.
SEAM_CONTRAST = 0.1
def drop_overlaps(rods, diameter_px, length_px=None, slit_cut=MAX_LINE_LEVEL, min_line_level=MIN_LINE_LEVEL, seams=True):
    """Keep, among lines that would make overlapping rods, the best one.

    Rods do not overlap, so two lines that cross each other (:func:`_cross`; such as a short
    line seen across the ends of a bundle of rods lying side by side) cannot both be rods. Nor
    can two lines (within 10 degrees of parallel) closer than ``EXCLUSION_D`` diameters in the
    middle of a common stretch at least two thirds of the shorter one long (:func:`_side_by_side`).
    In every clash the line of lower rank (score times ``LOOK_RANK`` of its look, :func:`_rank`)
    goes, lines being judged from the highest rank down, each only by the lines kept (so a line
    between two rods of higher rank goes and both rods stay). This removes a rod found twice,
    and a slit between two rods; a rod found twice keeps the ends of the longer of its lines
    (:func:`_take_longer_ends`). A line seen on the dark bodies that lost to a sharper
    line half a diameter or so beside it is the neighbour of that line's rod in a bundle, seen
    off its axis: it is moved to one diameter beside the sharper line if the photo there is as
    dark as a rod (:func:`_move_beside`), and kept if it clashes with no better line there. A
    line of the dark bodies kept on the seam between two rods side by side (:func:`_is_seam`)
    is replaced by the two rods' lines beside it, which are judged again with the others
    (with ``seams`` only: where the rods show a bright line). ``min_line_level`` is the least
    line level of a rod (:class:`rodvision.detection.levels.Levels`). These need the length prior: without it (the calibration's trials, which measure the
    diameter) lines are neither stretched nor moved by one diameter, which would set the
    spacing being measured.
    """
    rods, crossed_by, near = _clash_winners(rods, _rank(rods), diameter_px, _cross)
    # The lines kept stay in rank order, and their near pairs are among those found.
    rods, near = rods[crossed_by < 0].reset_index(drop=True), near_pairs_kept(near, crossed_by < 0, diameter_px)
    dropped_by = _first_clashes(near, diameter_px, _side_by_side)
    if not length_px:
        return rods[dropped_by < 0]
    rods = _take_longer_ends(rods, dropped_by, diameter_px, length_px)
    rods, moved = _move_beside(rods, dropped_by, diameter_px, slit_cut, min_line_level)
    seams = (dropped_by < 0) & _is_seam(rods, slit_cut) if seams else np.zeros(len(rods), bool)
    if moved.any() or seams.any():
        rods = pd.concat([rods[((dropped_by < 0) | moved) & ~seams], *_seam_sides(rods[seams], diameter_px)],
                         ignore_index=True)
        rods, dropped_by, _ = _clash_winners(rods, _rank(rods), diameter_px, _side_by_side)
    return rods[dropped_by < 0]


def _is_seam(rods, slit_cut):
    """Per row, whether the line is one of the dark bodies' lying on the seam between two rods
    side by side (see :func:`_seam_sides`).

    On a pair of thin rods touching side by side, neither showing its bright line, the look at
    the dark bodies sees one band two diameters wide, and its axis is the dark seam between the
    rods. Such a line is darker than the photo half a diameter to either side of it (by
    ``SEAM_CONTRAST`` at least: there lie the rods' axes), and the photo is as dark as a rod
    (at most ``slit_cut``) out to three quarters of a diameter on both sides (the two rods'
    outer rims; beside a single rod's axis that far out lies the background), and alike there
    (within ``SEAM_CONTRAST``: the seam lies midway between two alike rods; beside a rod at the
    edge of a bundle, whose weak line the bodies see, the background outside it is brighter
    than the neighbour on its other side).
    """
    looks = looks_of(rods).to_numpy()
    if not (looks == "body").any():
        return np.zeros(len(rods), bool)
    half = rods[["level_half_plus", "level_half_minus"]].to_numpy()
    rims = rods[["level_rim_plus", "level_rim_minus"]].to_numpy()
    return ((looks == "body") & (half.min(axis=1) >= rods["line_level"].to_numpy() + SEAM_CONTRAST)
            & (half.max(axis=1) <= slit_cut) & (rims.max(axis=1) <= slit_cut)
            & (np.abs(rims[:, 0] - rims[:, 1]) <= SEAM_CONTRAST))


def _seam_sides(seams, diameter_px):
    """The two lines of the rods beside each seam (:func:`_is_seam`): moved half a diameter to
    either side, each with the level on its axis as its ``line_level``, the seam's score and
    extent kept."""
    return [moved_across(seams, sign * 0.5 * diameter_px).assign(line_level=seams[name])
            for sign, name in ((1.0, "level_half_plus"), (-1.0, "level_half_minus"))]


def looks_of(rods):
    """The look that saw each line (its ``look`` column; "plain" for a table without one)."""
    return rods["look"] if "look" in rods else pd.Series("plain", index=rods.index)


def _rank(rods):
    """Each line's score times the ``LOOK_RANK`` of the look that saw it (plain without looks)."""
    looks = looks_of(rods).to_numpy()
    return rods["score"].to_numpy() * np.select([looks == look for look in LOOK_RANK], list(LOOK_RANK.values()), np.nan)


def _move_beside(rods, dropped_by, diameter_px, slit_cut, min_line_level=MIN_LINE_LEVEL):
    """Lines of the dark bodies dropped (row ``dropped_by``) by a line at least
    ``BESIDE_MIN_D`` diameters beside them, moved across to one diameter from that line, where
    its level beside it (``level_beside_plus`` or ``_minus``, see :func:`_line_candidates`) is
    a rod's (at least ``min_line_level``, at most ``slit_cut``); that level becomes their
    ``line_level``.

    In a bundle of thin rods the bodies' look sees each rod's axis pulled towards its
    neighbours, or the seams between rods (their axes half a diameter off): whichever it is,
    the rod beside the sharper line lies one diameter from it.

    Returns
    -------
    rods : pandas.DataFrame
        A copy, the moved lines moved.
    moved : numpy.ndarray of bool
        Per row, whether it was moved.
    """
    moved = np.zeros(len(rods), bool)
    looks = looks_of(rods).to_numpy()
    loser = np.flatnonzero((dropped_by >= 0) & (looks == "body"))
    winner = dropped_by[loser]
    x, y, ux, uy, _ = segments.line_geometry(rods, "length_px")
    # Offset of each loser's centre from its winner's line, along the winner's normal (-uy, ux).
    across = -(x[loser] - x[winner]) * uy[winner] + (y[loser] - y[winner]) * ux[winner]
    far = np.abs(across) >= BESIDE_MIN_D * diameter_px
    loser, winner, across = loser[far], winner[far], across[far]
    if len(loser) == 0:
        return rods, moved
    beside = np.where(across > 0, rods["level_beside_plus"].to_numpy()[winner],
                      rods["level_beside_minus"].to_numpy()[winner])
    fits = (beside >= min_line_level) & (beside <= slit_cut)
    loser, winner, across, beside = loser[fits], winner[fits], across[fits], beside[fits]
    step = np.sign(across) * diameter_px - across
    rods = rods.copy()
    rods.loc[loser, "x_px"] = x[loser] - step * uy[winner]
    rods.loc[loser, "y_px"] = y[loser] + step * ux[winner]
    rods.loc[loser, "line_level"] = beside
    moved[loser] = True
    return rods, moved


def _take_longer_ends(rods, dropped_by, diameter_px, length_px):
    """Each kept line (``dropped_by`` -1) shorter than ``rodvision.detection.refine.FRAGMENT_FRACTION``
    of the length prior, stretched along its axis over the longest line it
    dropped (row ``dropped_by``) that lies on it (within ``DUPLICATE_OFFSET_D`` and
    ``DUPLICATE_ANGLE_DEG``), if the two together are no longer than ``DUPLICATE_MAX_FRACTION``
    of the length prior: the same rod seen twice, the kept line placed most sharply across, the
    other seen over more of the rod's length (on the dark bodies, where the bright line is weak).
    """
    loser = np.flatnonzero(dropped_by >= 0)
    winner = dropped_by[loser]
    x, y, ux, uy, half = segments.line_geometry(rods, "length_px")
    dx, dy = x[loser] - x[winner], y[loser] - y[winner]
    along = dx * ux[winner] + dy * uy[winner]
    across = np.abs(-dx * uy[winner] + dy * ux[winner])
    facing = np.abs(ux[loser] * ux[winner] + uy[loser] * uy[winner])
    start, stop = np.minimum(-half[winner], along - half[loser]), np.maximum(half[winner], along + half[loser])
    union = stop - start
    fits = ((across <= DUPLICATE_OFFSET_D * diameter_px) & (facing >= np.cos(np.deg2rad(DUPLICATE_ANGLE_DEG)))
            & (union <= DUPLICATE_MAX_FRACTION * length_px) & (union > 2.0 * half[winner])
            & (2.0 * half[winner] < refine.FRAGMENT_FRACTION * length_px))
    if not fits.any():
        return rods
    # Per kept line, the longest union: sorted by it, the last of each winner.
    order = np.argsort(union[fits], kind="stable")
    best = pd.Series(np.flatnonzero(fits)[order]).groupby(winner[fits][order]).last()
    w, k = best.index.to_numpy(), best.to_numpy()
    middle = 0.5 * (start[k] + stop[k])
    rods = rods.copy()
    rods.loc[w, "x_px"] = x[w] + middle * ux[w]
    rods.loc[w, "y_px"] = y[w] + middle * uy[w]
    rods.loc[w, "length_px"] = union[k]
    return rods


def moved_across(rods, offset_px):
    """A copy of ``rods`` with each line moved ``offset_px`` across itself, along its normal
    (-uy, ux) (see :func:`rodvision.detection.segments.line_geometry`)."""
    theta = np.deg2rad(rods["angle_deg"].to_numpy())
    return rods.assign(x_px=rods["x_px"] + offset_px * np.sin(theta), y_px=rods["y_px"] + offset_px * np.cos(theta))


def lines_and_near_pairs(rods, diameter_px):
    """The rods' lines (:func:`rodvision.detection.segments.line_geometry`) and the pairs ``i < j`` (row
    positions) close enough to clash."""
    lines = segments.line_geometry(rods, "length_px")
    x, y = lines[0], lines[1]
    if len(rods) < 2:
        return lines, np.zeros(0, np.intp), np.zeros(0, np.intp)
    pairs = cKDTree(np.column_stack([x, y])).query_pairs(_near_reach_px(lines, diameter_px), output_type="ndarray")
    if len(pairs) == 0:
        return lines, np.zeros(0, np.intp), np.zeros(0, np.intp)
    return lines, np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])


def _near_reach_px(lines, diameter_px):
    """How far apart (pixels) the centres of two lines of :func:`lines_and_near_pairs` may be
    and the lines still come within a diameter of each other: the longest line, and a diameter."""
    return 2.0 * lines[4].max() + diameter_px


def near_pairs_kept(near, kept, diameter_px):
    """:func:`lines_and_near_pairs` of the rows ``kept`` (renumbered from 0), from ``near``,
    those of all rows: the pairs of rows kept, within the reach the lines kept set."""
    lines, i, j = near
    lines = tuple(values[kept] for values in lines)
    both = kept[i] & kept[j]
    if not both.any():
        return lines, i[both], j[both]
    renumbered = np.cumsum(kept) - 1
    i, j = renumbered[i[both]], renumbered[j[both]]
    x, y = lines[0], lines[1]
    within = (x[j] - x[i]) ** 2 + (y[j] - y[i]) ** 2 <= _near_reach_px(lines, diameter_px) ** 2
    return lines, i[within], j[within]


def _clash_winners(rods, rank, diameter_px, clashes):
    """The rods sorted by decreasing ``rank`` (rows renumbered from 0), per rod the row of the
    first better rod kept that ``clashes`` with it (:func:`_first_clashes`), and the sorted
    rods' lines and near pairs (:func:`lines_and_near_pairs`)."""
    rods = rods.iloc[np.argsort(-rank, kind="stable")].reset_index(drop=True)
    near = lines_and_near_pairs(rods, diameter_px)
    return rods, _first_clashes(near, diameter_px, clashes), near


def _first_clashes(near, diameter_px, clashes):
    """Per line of ``near`` (lines in decreasing rank and their near pairs ``i < j``, see
    :func:`lines_and_near_pairs`), the first better line kept that ``clashes`` (a function of
    the lines' geometry and a pair of index arrays, see :func:`_cross`) with it (-1: it is kept)."""
    lines, i, j = near  # i ranks higher
    dropped_by = np.full(len(lines[0]), -1)
    if len(i) == 0:
        return dropped_by
    clash = clashes(*lines, i, j, diameter_px)
    order = np.lexsort((j[clash], i[clash]))
    for a, b in zip(i[clash][order], j[clash][order]):
        if dropped_by[a] < 0 and dropped_by[b] < 0:
            dropped_by[b] = a
    return dropped_by


def is_parallel(ux, uy, i, j):
    return np.abs(ux[i] * ux[j] + uy[i] * uy[j]) >= np.cos(np.deg2rad(10.0))


def common_stretch(x, y, ux, uy, half, i, j):
    """Length of the stretch along line ``i`` that line ``j`` shares with it, and the offset
    of line ``j`` from line ``i`` in its middle, signed along ``i``'s normal (-uy, ux)."""
    dx, dy = x[j] - x[i], y[j] - y[i]
    along = dx * ux[i] + dy * uy[i]
    common_from, common_to = np.maximum(along - half[j], -half[i]), np.minimum(along + half[j], half[i])
    middle = 0.5 * (common_from + common_to)
    px, py = x[i] + middle * ux[i] - x[j], y[i] + middle * uy[i] - y[j]
    facing = np.sign(ux[i] * ux[j] + uy[i] * uy[j])
    return common_to - common_from, (px * uy[j] - py * ux[j]) * facing


def _side_by_side(x, y, ux, uy, half, i, j, diameter_px):
    """Whether lines ``i`` and ``j`` (centres ``x``, ``y``, unit directions ``ux``, ``uy``,
    half-lengths ``half``) are parallel and too close along a common stretch to be two rods."""
    common, across = common_stretch(x, y, ux, uy, half, i, j)
    return (is_parallel(ux, uy, i, j) & (np.abs(across) < EXCLUSION_D * diameter_px)
            & (common >= np.minimum(half[i], half[j]) * 2.0 / 3.0))


def _cross(x, y, ux, uy, half, i, j, diameter_px):
    """Whether lines ``i`` and ``j`` (as in :func:`_side_by_side`), not parallel, cross at
    least ``CROSS_INSET_D`` diameters inside both their ends (a rod whose end touches another's
    side does not count)."""
    dx, dy = x[j] - x[i], y[j] - y[i]
    sine = ux[i] * uy[j] - uy[i] * ux[j]
    parallel = is_parallel(ux, uy, i, j)
    sine = np.where(parallel, 1.0, sine)
    # The crossing point, as distances from each centre along its own line.
    t_i = (dx * uy[j] - dy * ux[j]) / sine
    t_j = (dx * uy[i] - dy * ux[i]) / sine
    inset_px = CROSS_INSET_D * diameter_px
    return ~parallel & (np.abs(t_i) < half[i] - inset_px) & (np.abs(t_j) < half[j] - inset_px)
