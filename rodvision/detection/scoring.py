"""Scoring of candidate lines: each gets a score in 0..1; fragments, weak lines and slits of
background between rods are dropped, then the overlaps are resolved (:mod:`rodvision.detection.overlaps`).
"""

import numpy as np
import pandas as pd

from rodvision.detection.candidates import min_length_px
from rodvision.detection.levels import DEFAULT, SLIT_MARGIN
from rodvision.detection.overlaps import (EXCLUSION_D, common_stretch, drop_overlaps, is_parallel, lines_and_near_pairs,
                                          looks_of)


ROD_COLUMNS = ("x_px", "y_px", "angle_deg", "length_px", "diameter_px", "score")
#: The columns of :func:`find_rods`' table: those of :class:`Detection`'s, and ``fill``.
FOUND_COLUMNS = list(ROD_COLUMNS) + ["fill"]
#: A line whose middle lies closer than this (diameters) to the edge of the region looked at is
#: that edge (a rod's axis lies half a diameter inside the wall it touches; on the photos of
#: :mod:`rodsim.render`, the cell's wall seen through the mirrored outside leaves a thin dark
#: seam at the region's edge, see :func:`rodvision.detection.pile_region.mirror_outside_cell`).
MIN_EDGE_DISTANCE_D = 0.2
#: Lines with fewer ridge points than this per pixel of their length are gaps bridged by the
#: profile, not lines.
MIN_SUPPORT = 0.5
#: A line of the dark bodies with a parallel line at most this many diameters beside it (and
#: at least ``EXCLUSION_D``) is a rod in a bundle, judged by its length stretched over its dark
#: body (see :func:`score_candidates`).
NEIGHBOUR_MAX_D = 1.3
#: Otsu's threshold on the line levels parts off rods whose line does not show when at least
#: this fraction of the lines below it were seen on the dark bodies only (see :func:`_parts_bodies`).
BODIES_BELOW = 0.75
#: Rods scoring below this are dropped; a line of the dark bodies kept whole is judged here by
#: its stretched length, but its score (by the length seen) may be lower (see :func:`score_candidates`).
MIN_SCORE = 0.3
#: A line of the dark bodies stretched to this fraction of the length prior or more spans a
#: whole rod (see :func:`score_candidates`).
WHOLE_ROD_FRACTION = 0.95
#: The slit cut lies at least ``SLIT_MARGIN`` above the lower quartile of the line levels, or
#: above their median where the look learned shows the rods' line (most lines seen are then
#: rods', whose level spreads with a thin line's place on the pixel grid; without a line, most
#: lines seen may be slits).
SLIT_FLOOR_PERCENTILE = {False: 25.0, True: 50.0}

def score_candidates(candidates, diameter_px, length_px, levels=DEFAULT, min_score=MIN_SCORE):
    """Score candidates, drop fragments, weak lines and duplicates; return the rod table.

    ``levels`` (:class:`rodvision.detection.levels.Levels`) bounds a rod's line level;
    ``min_score`` is the least score of a rod kept (``MIN_SCORE``).
    """
    rods = candidates.copy()
    # (The masks and scores are worked out on the columns' arrays: pandas' overhead per
    # operation was a third of this function's time on the calibration's trials.)
    column = {name: rods[name].to_numpy() for name in ("length_px", "seen_length_px", "support", "line_level",
                                                        "edge_distance_px")}
    # A line of the dark bodies stretched over a whole rod (WHOLE_ROD_FRACTION of the length prior)
    # passes the fragment cut and the score cut by its stretched length, but ranks in the overlap
    # exclusion by the score of the length seen (on short rods such a line, seen on part of one
    # rod in a bundle and pulled towards its neighbour, can run across the pair, and it must not
    # win against the rods' own lines). On "hard" 5 px/D photos of benchmarks/detect_accuracy.py
    # --full, where the bright line is weak, 99 of the 176 rods missed had a line so stretched
    # but seen on under half their length: mostly rods of a pair side by side, more often near
    # horizontal. The slit cut is judged on the lines seen long enough only (with these too, it
    # let the lines of a photo of fans of long rods leaning together at 3 px/D pass for seams
    # between rods).
    whole = np.zeros(len(rods), bool)
    if length_px:
        whole = (looks_of(rods).to_numpy() == "body") & (column["length_px"] >= WHOLE_ROD_FRACTION * length_px)
    seen_long = column["seen_length_px"] >= min_length_px(diameter_px, length_px)
    kept = ((seen_long | whole) & (column["support"] >= MIN_SUPPORT) & (column["line_level"] >= levels.min_line)
            & (column["edge_distance_px"] >= MIN_EDGE_DISTANCE_D * diameter_px))
    rods, seen_long, whole = rods[kept], seen_long[kept], whole[kept]
    if rods.empty:
        return pd.DataFrame(columns=FOUND_COLUMNS, dtype=float)
    # Without the length prior (the calibration's trials) the lines of the bodies are not told
    # apart in the cut: there it took a trial diameter a third of the rods' on a photo at 8 px/D.
    judged = seen_long if seen_long.any() else np.ones(len(rods), bool)
    on_bodies = looks_of(rods).to_numpy()[judged] == "body" if length_px else None
    cut = (slit_level_cut(rods["line_level"].to_numpy()[judged], on_bodies, SLIT_FLOOR_PERCENTILE[levels.line_shows])
           if levels.tells_slits else np.inf)
    below_cut = rods["line_level"].to_numpy() <= cut
    rods, whole = rods[below_cut], whole[below_cut]
    if rods.empty:
        return pd.DataFrame(columns=FOUND_COLUMNS, dtype=float)
    contrast = np.clip(rods["strength"].to_numpy() / (0.5 * _reference_strength(rods)), 0.0, 1.0)
    length_fit = whole_fit = 1.0  # judged by the length seen, and stretched for the lines kept whole
    if length_px:
        beside = _beside_a_neighbour(rods, diameter_px)
        length_fit, whole_fit = (_length_fit(rods, stretched, length_px)
                                 for stretched in (beside, beside | whole))
    line_level = rods["line_level"].to_numpy()
    rod_level = float(np.percentile(line_level, 25))
    brightness_fit = np.clip(1.0 - (line_level - rod_level) / max(cut - rod_level, 1e-3), 0.0, 1.0) if np.isfinite(cut) else 1.0
    sureness = contrast * rods["fill"].to_numpy() * np.sqrt(brightness_fit)
    rods["score"] = np.clip(sureness * length_fit, 0.0, 1.0)
    rods["diameter_px"] = diameter_px
    rods = rods[sureness * whole_fit >= min_score]
    rods = drop_overlaps(rods, diameter_px, length_px, cut, levels.min_line, levels.seams)
    return rods[FOUND_COLUMNS].reset_index(drop=True)


def _length_fit(rods, stretched, length_px):
    """Per row, how well the line's length fits the length prior (1 at ``length_px``, a
    Gaussian of relative width 0.35 about it, at least 0.5 for a line seen longer), judged by
    its stretched length (``length_px`` column) where ``stretched``, else by the length seen."""
    judged_px = np.where(stretched, rods["length_px"], rods["seen_length_px"])
    fit = np.exp(-0.5 * ((judged_px / length_px - 1.0) / 0.35) ** 2)
    return np.where(rods["seen_length_px"] > length_px, np.maximum(fit, 0.5), fit)


def _beside_a_neighbour(rods, diameter_px):
    """Per row, whether the line is one of the dark bodies' with a line parallel to it
    ``EXCLUSION_D`` to ``NEIGHBOUR_MAX_D`` diameters beside it along at least half its length
    (stretched, see :func:`_extend_to_dark_extent`): a rod in a bundle, and its neighbour.

    The score of such a line judges its stretched length, not the length seen: the bodies' look
    fades where the neighbour lies alongside. (On the photos of ``benchmarks/detect_accuracy.py
    --full`` at 3 px/D, size given, judged by the length seen, the second rod of a pair side by
    side was the most common miss on "hard" photos: 17 of 35 on alpha 20, seed 1. Judging
    every line of the bodies by its stretched length instead let in lines across bundles of
    short rods.)
    """
    beside = np.zeros(len(rods), bool)
    body = looks_of(rods).to_numpy() == "body"
    if not body.any():
        return beside
    lines, i, j = lines_and_near_pairs(rods, diameter_px)
    half = lines[4]
    for a, b in ((i, j), (j, i)):
        common, across = common_stretch(*lines, a, b)
        near = (body[a] & is_parallel(lines[2], lines[3], a, b) & (np.abs(across) >= EXCLUSION_D * diameter_px)
                & (np.abs(across) <= NEIGHBOUR_MAX_D * diameter_px) & (common >= half[a]))
        beside[a[near]] = True
    return beside


def _reference_strength(rods):
    """Per rod, the strength of a clear line: the upper quartile of the strengths of the lines
    seen on the rods' bright lines, or on their dark bodies (another scale) for those."""
    body = (rods["look"] == "body").to_numpy() if "look" in rods else np.zeros(len(rods), bool)
    reference = np.zeros(len(rods))
    for group in (body, ~body):
        if group.any():
            reference[group] = np.percentile(rods["strength"].to_numpy()[group], 75)
    return reference


def slit_level_cut(line_level, on_bodies=None, floor_percentile=SLIT_FLOOR_PERCENTILE[False]):
    """Brightness above which a line is a slit of background between two rods, not a rod's line.

    A rod's line, seen through the rod, is dimmer than the clear background (1 after the
    illumination is divided out) and about equally bright on every rod; a slit is the
    background itself. The cut is Otsu's threshold between the two groups, kept between ``SLIT_MARGIN``
    above the ``floor_percentile`` of all lines (see ``SLIT_FLOOR_PERCENTILE``) and halfway from
    the rods' level (their lower quartile) to the background,
    and never above ``rodvision.detection.levels.MAX_LINE_LEVEL``. Where Otsu's threshold parts rods whose line does not show
    (seen on the dark bodies, ``on_bodies``: per line, whether it was) from the rods' lines
    (:func:`_parts_bodies`), the cut is judged again on the lines above it.
    """
    from skimage.filters import threshold_otsu

    rod_level = float(np.percentile(line_level, 25))
    low = float(np.percentile(line_level, floor_percentile)) + SLIT_MARGIN
    high = min(0.5 * (rod_level + 1.0), DEFAULT.max_line)
    if len(line_level) < 4 or np.ptp(line_level) < 1e-6:
        return high
    threshold = threshold_otsu(line_level)
    if on_bodies is not None and _parts_bodies(line_level, on_bodies, threshold):
        above = line_level > threshold
        return slit_level_cut(line_level[above], on_bodies[above], floor_percentile)
    return float(min(np.clip(threshold, low, max(low, high)), DEFAULT.max_line))


def _parts_bodies(line_level, on_bodies, threshold):
    """Whether ``threshold`` parts the lines of rods whose line does not show from the rods'
    lines (see :func:`slit_level_cut`), not the rods from the slits.

    On a photo of thin rods the look at the dark bodies finds many rods whose bright line does
    not show (a rod half a pixel off the grid, where the photo averages line and rims): darker
    than the rods' lines, they make a group of their own, and where the slits are few, Otsu's
    threshold parts them from the rods' lines. Then at least ``BODIES_BELOW`` of the lines below
    the threshold were seen on the bodies only, and those above it are as alike as the lines of
    one kind of rod (their interquartile range under ``SLIT_MARGIN``; beside few rods' lines,
    slits, as wide as the gaps between rods, vary more). (Without this, on the photos of
    ``benchmarks/detect_accuracy.py --full`` at 3 px/D, size given, the cut dropped nearly every
    rod whose line shows on 3 of the 45: 1 rod in 6 to 2 in 3 missed.)
    """
    below = line_level <= threshold
    if not below.any() or (~below).sum() < 4:
        return False
    lower, upper = np.percentile(line_level[~below], [25, 75])
    return bool(np.mean(on_bodies[below]) >= BODIES_BELOW and upper - lower < SLIT_MARGIN)
