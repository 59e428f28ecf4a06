"""Find every rod in a backlit photo: centre, angle and length with sub-pixel accuracy.

The stages, each in its own module:

1. :mod:`rodvision.ridges`: divide out the illumination, run a Hessian ridge filter at a scale
   set by the rod diameter D, and keep the centres of bright lines flanked by dark rims, by
   hysteresis on ridge strength relative to the image noise.
2. :mod:`rodvision.segments`: group those points into straight segments by direction.
3. :mod:`rodvision.refine`: chain collinear fragments, cut each line into rods where its
   strength fades (rod ends), using the length prior for rods that touch end to end, and fit
   each rod by least squares.
4. here: score each rod, drop weak fragments, slits of background between rods (brighter
   than a rod's line seen through the rod) and lines that would make overlapping rods.

Photos of thin rods (under ``ridges.NATIVE_FROM_PX``, 7.9 px/D) are upsampled for the filter
and looked at three times: as they are, averaged along the rods' direction so that weak lines
show, and at the rods' dark bodies (a centre-surround filter whose ridges are the rods' axes)
for lines too weak to see; the bodies' rods are kept where they are many more than the lines'
(:func:`find_rods`). Large photos are processed in overlapping tiles so that memory stays
bounded.

Pixel coordinates: origin at the centre of the top-left pixel, y down; ``angle_deg`` in
(-90, 90], counter-clockwise as seen (a rod rising to the right has a positive angle).
"""

from dataclasses import dataclass, field

import cv2
import numba
import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

from rodsim.errors import InputError
from rodvision import refine, ridges, segments

ROD_COLUMNS = ("x_px", "y_px", "angle_deg", "length_px", "diameter_px", "score")
#: The columns of :func:`find_rods`' table: those of :class:`Detection`'s, and ``fill``.
FOUND_COLUMNS = list(ROD_COLUMNS) + ["fill"]

#: Hysteresis on ridge strength, in units of the strength white noise alone gives.
LOW_NOISE_UNITS = 1.5
HIGH_NOISE_UNITS = 3.0
#: A line's centre must be brighter than the smoothed image D/3 either side by this many
#: noise standard deviations (of the smoothed image).
FLANK_NOISE_UNITS = 0.5
#: Within this many diameters of the floor, on photos of thin rods with a length prior, a ridge
#: point of a line along the floor needs a dark rim on its lower side only
#: (:func:`rodvision.ridges.ridge_points`): below the floor the photo is mirrored, so a rod lying
#: on it has a dark band twice as wide below, its line's centre shifts towards the upper, narrow
#: rim, and that rim blurs into the background at 3 px/D. (Along the walls, where the mirrored
#: wall leaves a dark seam, one rim joined the lines of rods standing on one another there.)
ONE_RIM_EDGE_D = 1.0
#: Photos of more pixels than a square this many pixels wide (of the filter's grid) are processed
#: in tiles with cores that wide (see :func:`rod_candidates`).
TILE_CORE_PX = 2048
#: Illumination is estimated over blocks of this many diameters (at least).
BACKGROUND_BLOCK_D = 8.0
#: Rods shorter than this fraction of the length prior are fragments, not rods.
MIN_LENGTH_FRACTION = 0.4
#: Without a length prior, lines shorter than this many diameters are not kept.
MIN_LENGTH_D = 3.0
#: The slit cut lies at least this far above the rods' line level (which varies by about this
#: much over a photo, where the illumination is not perfectly divided out).
SLIT_MARGIN = 0.1
#: A line this bright (the background being 1) is never a rod's line seen through the rod.
MAX_LINE_LEVEL = 0.95
#: A line this dark (the background being 1) is not a rod's axis but the edge of an opaque
#: region (a wall), which the look at the dark bodies sees like a rod with a neighbour on one
#: side. (The rods' rims pass about a tenth of the light on the photos of :mod:`rodsim.render`,
#: their axes more; photos of rods with darker rims need a lower value.)
MIN_LINE_LEVEL = 0.1
#: A line whose middle lies closer than this (diameters) to the edge of the region looked at is
#: that edge (a rod's axis lies half a diameter inside the wall it touches; on the photos of
#: :mod:`rodsim.render`, the cell's wall seen through the mirrored outside leaves a thin dark
#: seam at the region's edge, see :func:`rodvision.pile_region.mirror_outside_cell`).
MIN_EDGE_DISTANCE_D = 0.2
#: On photos of thin rods, with a length prior, a line crossing the edge of the region looked
#: at by this many degrees or more is cut there (:func:`_clip_to_mask`).
MIN_CROSSING_DEG = 10.0
#: Two lines of one rod (see :func:`_take_longer_ends`) lie within this many diameters and
#: degrees of each other, and together no longer than this fraction of the length prior.
DUPLICATE_OFFSET_D = 0.35
DUPLICATE_ANGLE_DEG = 3.0
DUPLICATE_MAX_FRACTION = 1.1
#: Two parallel lines closer than this (diameters) cannot both be rods' lines.
EXCLUSION_D = 0.8
#: Lines with fewer ridge points than this per pixel of their length are gaps bridged by the
#: profile, not lines.
MIN_SUPPORT = 0.5
#: A line of the dark bodies with a parallel line at most this many diameters beside it (and
#: at least ``EXCLUSION_D``) is a rod in a bundle, judged by its length stretched over its dark
#: body (see :func:`_finish`).
NEIGHBOUR_MAX_D = 1.3
#: Two lines crossing this many diameters inside both their ends cannot both be rods.
CROSS_INSET_D = 1.0
#: In the overlap exclusion, a line found on each look at the photo ranks as if its score were
#: multiplied by this: the plain look measures most sharply, the look at the dark rod bodies
#: least (see :func:`_views`).
LOOK_RANK = {"plain": 1.0, "along": 0.5, "body": 0.25}
#: The lines seen on the dark rod bodies are used only if with them this many times more rods
#: are found than on the bright lines alone (the lines are too weak to see on many rods); where
#: the lines show, the bodies add few rods, and some spurious ones.
BODY_GAIN = 1.4
#: ``BODY_GAIN`` when the rod length is known too (the length prior judges and places the
#: bodies' lines, see :func:`_drop_overlaps`). On the photos of ``benchmarks/detect_accuracy.py
#: --full``, size given, the bodies find 1.14 to 1.52 times more rods than the lines on clean
#: photos at 3 px/D (where a thin rod half a pixel off the grid shows no line), 1.0 to 1.06 on
#: clean and typical ones at 5. (Without the length prior, as in the calibration's trials, this
#: gain would take the bodies at too small a trial diameter on 8 px/D photos.)
SIZED_BODY_GAIN = 1.15
#: With a length prior, on thin rods (under ``SIZED_BODY_RING_BELOW_PX``), the look at the dark
#: bodies compares each pixel's disc with a ring out to this many diameters
#: (:func:`rodvision.ridges.body_darkness`), not one: out to one diameter the ring takes in the
#: bright line of a neighbour touching the rod as soon as the diameter given is a few per cent
#: too large, as the calibration measures it on blurred photos of thin rods (3.24-3.30 px for
#: 3). On a typical 3 px/D photo of 80 alpha-8 rods, given 1.00, 1.08 and 1.10 times the true
#: diameter: F1 0.847, 0.757, 0.765 out to one diameter; 0.906, 0.901, 0.910 out to 0.9. On
#: ``benchmarks/detect_accuracy.py --full --scales 3`` (calibrated) F1 clean, typical, hard
#: 0.912, 0.889, 0.945 -> 0.934, 0.935, 0.936: on hard photos, whose bright line is weak, a
#: pair side by side shows as one dark band two diameters wide, which a ring out to one
#: diameter measures better. (Without the prior, in the calibration's trials, the narrower ring
#: cut the lines of short rods: a length a third short at alpha 8.)
SIZED_BODY_RING_D = 0.9
#: Rods thinner than this (pixels of the photo) are looked at with ``SIZED_BODY_RING_D``: those
#: that the integer zoom ceil(8 / D), for which it was tuned, upsampled 3 times or more.
SIZED_BODY_RING_BELOW_PX = 0.5 * ridges.MIN_FILTER_DIAMETER_PX
#: A line of the dark bodies that a sharper line this many diameters or more beside it drops
#: is moved to one diameter from that line (see :func:`_move_beside`).
BESIDE_MIN_D = 0.4
#: The line level is also measured this many diameters across each line, along its normal
#: (see :func:`_median_along_middle`): one diameter out, where a neighbour in a bundle lies
#: (:func:`_move_beside`); half a diameter and three quarters out, where the axes and the outer
#: rims of two rods lie if the line is the seam between them (:func:`_is_seam`).
BESIDE_OFFSETS_D = {"level_beside_plus": 1.0, "level_beside_minus": -1.0, "level_half_plus": 0.5,
                    "level_half_minus": -0.5, "level_rim_plus": 0.75, "level_rim_minus": -0.75}
#: A line of the dark bodies is the seam between two rods side by side when the photo half a
#: diameter to either side of it (their axes) is brighter than along it by this much.
SEAM_CONTRAST = 0.1
#: Otsu's threshold on the line levels parts off rods whose line does not show when at least
#: this fraction of the lines below it were seen on the dark bodies only (see :func:`_parts_bodies`).
BODIES_BELOW = 0.75
#: Rods scoring below this are dropped; a line of the dark bodies kept whole is judged here by
#: its stretched length, but its score (by the length seen) may be lower (see :func:`_finish`).
MIN_SCORE = 0.3
#: A line of the dark bodies stretched to this fraction of the length prior or more spans a
#: whole rod (see :func:`_finish`).
WHOLE_ROD_FRACTION = 0.95
#: A line seen on the dark rod bodies is stretched along its axis while the photo there stays
#: darker than its line level plus this fraction of the way to the background (see
#: :func:`_extend_to_dark_extent`).
DARK_FRACTION = 0.25


@dataclass
class Detection:
    """The rods found in one photo.

    Attributes
    ----------
    rods : pandas.DataFrame
        One row a rod: ``x_px``, ``y_px`` (centre), ``angle_deg``, ``length_px`` (tip to tip),
        ``diameter_px``, ``score`` (0..1, how sure the detector is).
    diameter_px, length_px : float
        The rod size used.
    calibration : dict
        ``diameter`` and ``length``: each a dict with ``source`` ("auto" or "given"),
        ``value_px`` and ``spread_px`` (the estimate's spread; 0 when given).
    """

    rods: pd.DataFrame
    diameter_px: float
    length_px: float
    calibration: dict = field(default_factory=dict)


def detect_rods(image, *, diameter_px=None, length_px=None, mask=None):
    """Find the rods in a backlit photo.

    Parameters
    ----------
    image : numpy.ndarray
        2-D photo, background bright (any float or integer scale; the illumination is divided
        out here).
    diameter_px, length_px : float, optional
        Rod diameter and tip-to-tip length in pixels. Estimated from the photo when not given
        (:func:`rodvision.calibrate.estimate_rod_size_px`).
    mask : numpy.ndarray of bool, optional
        Where to look (the pile region); rods are reported only where their line lies in it.

    Returns
    -------
    Detection

    Raises
    ------
    InputError
        The image is not a 2-D numeric array, or a size or the mask makes no sense.
    """
    image = _checked_image(image)
    mask = _checked_mask(mask, image.shape)
    check_size_px("diameter_px", diameter_px)
    check_size_px("length_px", length_px)
    if diameter_px is not None and length_px is not None and length_px < diameter_px:
        raise InputError(f"length_px: must be at least diameter_px, got {length_px!r} < {diameter_px!r}")
    calibration = {}
    if diameter_px is None or length_px is None:
        from rodvision.calibrate import estimate_rod_size_px

        auto_d, auto_l, info = estimate_rod_size_px(image, mask=mask, diameter_px=diameter_px)
        calibration["diameter"] = info["diameter"] if diameter_px is None else _given(diameter_px)
        calibration["length"] = info["length"] if length_px is None else _given(length_px)
        diameter_px = auto_d if diameter_px is None else float(diameter_px)
        length_px = auto_l if length_px is None else float(length_px)
    else:
        calibration = {"diameter": _given(diameter_px), "length": _given(length_px)}
    rods = find_rods(image, float(diameter_px), float(length_px), mask)
    return Detection(rods=rods, diameter_px=float(diameter_px), length_px=float(length_px), calibration=calibration)


def find_rods(image, diameter_px, length_px=None, mask=None):
    """The detector proper, for a known rod size (``length_px`` None: no length prior).

    Returns the rod table of :class:`Detection` (``score`` included), plus a ``fill`` column.
    """
    on_lines, with_bodies = line_and_body_rods(image, diameter_px, length_px, mask)
    gain = SIZED_BODY_GAIN if length_px else BODY_GAIN
    return with_bodies if bodies_help(on_lines, with_bodies, gain) else on_lines


def line_and_body_rods(image, diameter_px, length_px=None, mask=None):
    """The rods found on the bright lines alone, and those found with the dark bodies too
    (:func:`find_rods` keeps one of the two, see :func:`bodies_help`; the same table twice on
    photos of rods wide enough not to be looked at for bodies)."""
    candidates = rod_candidates(image, diameter_px, length_px, mask)
    body = candidates["look"] == "body" if "look" in candidates else pd.Series(False, index=candidates.index)
    on_lines = _finish(candidates[~body], diameter_px, length_px)
    return on_lines, _finish(candidates, diameter_px, length_px) if body.any() else on_lines


def bodies_help(on_lines, with_bodies, gain=BODY_GAIN):
    """Whether the rods found with the dark bodies are to be kept: more than ``gain`` times as
    many as on the bright lines alone (``BODY_GAIN``, or ``SIZED_BODY_GAIN`` with a length prior)."""
    return len(with_bodies) > gain * len(on_lines)


def rod_candidates(image, diameter_px, length_px=None, mask=None):
    """Every line the detector sees, before scoring (see :func:`rodvision.refine.rods_from_chains`).

    A large photo is processed in overlapping tiles (so memory stays bounded): each tile's
    candidates are kept where their centre lies in the tile's own core, and the overlap is wide
    enough to hold a whole rod around any such centre. A photo of no more pixels than a tile's
    core is processed whole, whatever its shape (a tile with its overlap holds more): on the
    benchmark photo of ``benchmarks/detect_speed.py`` (1632 x 2163 px) a second tile, of the
    115 rows beyond the first core and the overlap above them, cost a tenth of the detection.
    """
    zoom = ridges.filter_zoom(diameter_px)
    core_px = max(int(TILE_CORE_PX / zoom), 64)
    height, width = image.shape
    if height * width <= (core_px + 1) ** 2:
        return _tile_candidates(image, diameter_px, length_px, mask)
    overlap_px = int(np.ceil((length_px or 0.0) / 2.0 + 3.0 * diameter_px + BACKGROUND_BLOCK_D * diameter_px))
    found = []
    for top in range(0, height, core_px):
        for left in range(0, width, core_px):
            rows = slice(max(top - overlap_px, 0), min(top + core_px + overlap_px, height))
            cols = slice(max(left - overlap_px, 0), min(left + core_px + overlap_px, width))
            tile = _tile_candidates(image[rows, cols], diameter_px, length_px, None if mask is None else mask[rows, cols])
            tile["x_px"] += cols.start
            tile["y_px"] += rows.start
            in_core = tile["x_px"].between(left - 0.5, left + core_px - 0.5, inclusive="left") & tile["y_px"].between(
                top - 0.5, top + core_px - 0.5, inclusive="left")
            found.append(tile[in_core])
    return pd.concat(found, ignore_index=True)


def _tile_candidates(image, diameter_px, length_px, mask):
    """:func:`rod_candidates` on one piece of photo, each with the distance of its line from the
    edge of ``mask`` (``edge_distance_px``, see :func:`_edge_distance_px`)."""
    found = _tile_lines(image, diameter_px, length_px, mask)
    found["edge_distance_px"] = _edge_distance_px(mask, found)
    return found


def _tile_lines(image, diameter_px, length_px, mask):
    """The lines of :func:`_tile_candidates`: looked for on the photo upsampled first if the
    rods are thin (:func:`rodvision.ridges.upsample_for_filter`)."""
    block_px = _background_block_px(diameter_px, length_px)
    big, big_mask, zoom = ridges.upsample_for_filter(image, diameter_px, mask)
    if zoom == 1:
        normalised = ridges.normalise_illumination(image, block_px)
        return _line_candidates(normalised, ridges.noise_sigma(normalised), None, diameter_px, length_px, mask)
    # The noise is that of the photo's own pixels (upsampling correlates neighbours).
    noise = ridges.noise_sigma(ridges.normalise_illumination(image, block_px))
    sizes = (diameter_px * zoom, None if length_px is None else length_px * zoom)
    ring_d = SIZED_BODY_RING_D if length_px and diameter_px < SIZED_BODY_RING_BELOW_PX else 1.0
    inside = _inside_px(big_mask) if length_px else None  # the same for every look
    found = pd.concat([_line_candidates(*view, *sizes, big_mask, zoom, inside).assign(look=look)
                       for look, view in _views(ridges.normalise_illumination(big, block_px * zoom), noise,
                                                sizes[0], zoom, ring_d).items()], ignore_index=True)
    # Pixel centres: original x maps to zoom * x + (zoom - 1) / 2 on the upsampled grid.
    for name in ("x_px", "y_px"):
        found[name] = (found[name] - 0.5 * (zoom - 1)) / zoom
    for name in ("length_px", "seen_length_px", "residual_px"):
        found[name] = found[name] / zoom
    found["strength"] = found["strength"] * zoom**2
    return found


def _inside_px(mask):
    """The distance (pixels, float32) of each pixel of ``mask`` from its outside, or None
    without a mask."""
    return None if mask is None else cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 5)


def _views(normalised, noise, diameter_px, zoom, ring_d=1.0):
    """The looks (keys of ``LOOK_RANK``) at a photo of thin rods upsampled ``zoom`` times.

    Thin lines lie on few pixels: the photo is looked at as it is ("plain"); averaged along the
    rods ("along", :func:`rodvision.ridges.smooth_along_lines`: weak lines show up, the noise
    falls by about the square root of the photo pixels averaged); and, averaged so, at the rods'
    dark bodies ("body", :func:`rodvision.ridges.body_darkness` with its ring out to ``ring_d``
    diameters, brightest on each rod's axis: for lines too weak to see). The overlap exclusion
    keeps the best of a clash.

    Returns
    -------
    dict
        Per look: the image to find lines on, its pixel noise, and the image whose brightness
        along a line is its line level (None: the same image).
    """
    along = ridges.smooth_along_lines(normalised, diameter_px)
    along_noise = noise / np.sqrt(2.0 * ridges.ALONG_SMOOTHING_D * diameter_px / zoom + 1.0)
    body_noise = along_noise / (0.5 * np.sqrt(np.pi) * diameter_px / zoom)
    return {"plain": (normalised, noise, None), "along": (along, along_noise, None),
            "body": (ridges.body_darkness(along, diameter_px, ring_d), body_noise, along)}


def _background_block_px(diameter_px, length_px):
    return max(BACKGROUND_BLOCK_D * diameter_px, length_px or 0.0)


def _line_candidates(seen, noise, level_image, diameter_px, length_px, mask, zoom=1, inside=None):
    """:func:`rod_candidates` on an image ``seen`` of the photo (illumination-normalised, maybe
    transformed, see :func:`_views`) on a grid ``zoom`` times finer than the photo (sizes in its
    pixels). ``noise`` is the pixel noise of ``seen`` (in units of the photo's pixels). The line
    level of each candidate is measured on ``level_image`` (smoothed as ``seen`` is) if given,
    else on ``seen`` smoothed; on photos of thin rods (``zoom`` above 1), with a length prior,
    lines running through the edge of ``mask`` are cut there (:func:`_clip_to_mask`) and, as the
    bright line fades before the rod's tips, the candidates are then stretched over their rods'
    dark bodies (:func:`_extend_to_dark_extent`). With a length prior, the columns of
    :data:`BESIDE_OFFSETS_D` hold the line level at those offsets across each line
    (:func:`_median_along_middle`; only :func:`_move_beside` and :func:`_is_seam`, which need the prior,
    read them). ``inside`` (:func:`_inside_px` of ``mask``, given only on those photos) is where
    the lines are cut and stretched to.
    """
    sigma_px = ridges.ridge_sigma_px(diameter_px, zoom)
    field_ = ridges.ridge_field(seen, sigma_px)
    unit, smoothed_noise = ridges.noise_units(noise, sigma_px, zoom)
    points = ridges.ridge_points(
        field_, LOW_NOISE_UNITS * unit, HIGH_NOISE_UNITS * unit, ridges.flank_px(diameter_px, zoom),
        FLANK_NOISE_UNITS * smoothed_noise, mask, inside, ONE_RIM_EDGE_D * diameter_px,
    )
    point_segment = segments.group_ridge_points(points, seen.shape, diameter_px)
    segs = segments.fit_segments(points, point_segment)
    chain_of_segment = np.full(int(point_segment.max()) + 1 if point_segment.size else 0, -1)
    # On an upsampled photo of thin rods, fragments of one rod's line are too noisy to be told from a
    # line beside it: keeping such pairs apart there cost F1 0.908 -> 0.882 at 3 px/D (--full grid).
    chain_of_segment[segs["label"].to_numpy()] = refine.chain_segments(segs, diameter_px, keep_side_by_side_apart=zoom == 1)
    point_chain = np.where(point_segment >= 0, chain_of_segment[np.maximum(point_segment, 0)], -1)
    rods = refine.rods_from_chains(field_, points, point_chain, diameter_px, length_px,
                                   _min_length_px(diameter_px, length_px), ridges.flank_px(diameter_px, zoom))
    if inside is not None:
        rods = _clip_to_mask(rods, inside)
    rods["seen_length_px"] = rods["length_px"]
    smoothed_level = field_.smoothed
    if level_image is not None:
        smoothed_level = ridges.smooth(level_image, sigma_px)
        rods["line_level"] = _median_along_middle(smoothed_level, rods)
    if length_px and zoom > 1:
        rods = _extend_to_dark_extent(smoothed_level, rods, length_px, inside)
    if length_px:
        offsets_px = np.array(list(BESIDE_OFFSETS_D.values())) * diameter_px
        for name, level in zip(BESIDE_OFFSETS_D, _median_along_middle(smoothed_level, rods, offsets_px)):
            rods[name] = level
    return rods


def _moved_across(rods, offset_px):
    """A copy of ``rods`` with each line moved ``offset_px`` across itself, along its normal
    (-uy, ux) (see :func:`rodvision.segments.line_geometry`)."""
    theta = np.deg2rad(rods["angle_deg"].to_numpy())
    return rods.assign(x_px=rods["x_px"] + offset_px * np.sin(theta), y_px=rods["y_px"] + offset_px * np.cos(theta))


def _clip_to_mask(rods, inside):
    """Each line that crosses the edge of the region looked at (at ``MIN_CROSSING_DEG`` or
    more), cut where it leaves the region. ``inside``: the distance (pixels, float32) from the
    outside of the region, 0 outside.

    A rod touching a wall ends there; beyond it, on the photo mirrored outside the cell
    (:func:`rodvision.pile_region.mirror_outside_cell`), lies its mirror image, so its line
    runs on through the wall and its middle would lie off the rod's. (A line running along the
    edge is the edge itself, see ``MIN_EDGE_DISTANCE_D``, and is left whole.)
    """
    if rods.empty:
        return rods
    x, y, ux, uy, half = segments.line_geometry(rods, "length_px")
    quarter = 0.5 * half
    rise = np.abs(ridges.sample_bilinear(inside, x + quarter * ux, y + quarter * uy)
                  - ridges.sample_bilinear(inside, x - quarter * ux, y - quarter * uy))
    crossing = rise >= np.sin(np.deg2rad(MIN_CROSSING_DEG)) * 2.0 * quarter
    steps = np.arange(0.0, np.ceil(half.max()) + 1.0)
    ends = []
    for sign in (-1.0, 1.0):
        s = sign * np.minimum(steps[None, :], half[:, None])
        out = ridges.sample_bilinear(inside, x[:, None] + s * ux[:, None], y[:, None] + s * uy[:, None]) < 0.5
        # The last step inside before the first one outside (all of it when the middle is outside).
        cut = crossing & out.any(axis=1) & ~out[:, 0]
        ends.append(sign * np.where(cut, np.minimum(steps[np.maximum(np.argmax(out, axis=1) - 1, 0)], half), half))
    start, stop = ends
    rods = rods.copy()
    rods["x_px"] = x + 0.5 * (start + stop) * ux
    rods["y_px"] = y + 0.5 * (start + stop) * uy
    rods["length_px"] = stop - start
    return rods


def _extend_to_dark_extent(smoothed, rods, length_px, inside=None):
    """Lines seen on the dark rod bodies, stretched along their axis over the whole dark body.

    The look at the bodies fades where a neighbour lies alongside a rod (the rod's surround is
    dark there too), so in a bundle of staggered parallel rods it sees only part of each rod,
    off centre. Along the line's axis, though, the rod stays dark up to its tip. Both ends of a
    line shorter than ``length_px`` are moved out to where ``smoothed`` (the image whose
    brightness along a line is its line level; the background is 1) turns brighter than the
    line's level plus ``DARK_FRACTION`` of the way to the background, or leaves the region
    looked at (``inside``, as in :func:`_clip_to_mask`: a rod ends at a wall), if the line so
    stretched is no longer than ``length_px``; else (rods end to end, a line across several
    rods) the line stays as seen.

    The length seen on the bodies stays in ``seen_length_px``, which the fragment cut and the
    score judge (:func:`_finish`): a line across a bundle of rods is dark all along too, and
    must not gain by being stretched. The score judges the stretched length only of a line with
    a rod's line parallel to it one diameter or so beside it (:func:`_beside_a_neighbour`),
    seen on part of it for that neighbour.
    """
    if rods.empty:
        return rods
    length = rods["length_px"].to_numpy()
    reach = np.maximum(length_px - length, 0.0)  # how far the two ends may move out together
    steps = np.arange(1.0, np.ceil(reach.max()) + 2.0)
    theta = np.deg2rad(rods["angle_deg"].to_numpy())
    ux, uy = np.cos(theta), -np.sin(theta)
    x, y = rods["x_px"].to_numpy(), rods["y_px"].to_numpy()
    level = rods["line_level"].to_numpy()
    cut = level + DARK_FRACTION * (1.0 - level)
    # The body ends one step before the first bright step out.
    back, front = (steps[_first_bright_steps(smoothed, inside, x, y, sign * ux, sign * uy, 0.5 * length, steps, cut, reach)]
                   - 1.0 for sign in (-1.0, 1.0))
    stretch = (back < reach) & (front < reach) & (back + front <= reach)
    back, front = np.where(stretch, back, 0.0), np.where(stretch, front, 0.0)
    return rods.assign(x_px=x + 0.5 * (front - back) * ux, y_px=y + 0.5 * (front - back) * uy,
                       length_px=length + back + front)


def _first_bright_steps(smoothed, inside, x, y, ux, uy, start, steps, cut, reach):
    """Per line (centre ``x``, ``y``), the first of ``steps`` out along ``ux``, ``uy`` from
    ``start`` where ``smoothed`` is at least ``cut``, or beyond ``reach``, or outside ``inside``
    (if given; see :func:`_extend_to_dark_extent`). Walked a few steps at a time (more each
    time) for the lines whose end is still not found: most bodies end within a few steps."""
    first = np.zeros(len(x), np.intp)
    todo = np.arange(len(x))
    done, size = 0, 8
    while todo.size:
        chunk = steps[done:done + size]
        s = start[todo, None] + chunk[None, :]
        xs, ys = x[todo, None] + s * ux[todo, None], y[todo, None] + s * uy[todo, None]
        bright = (ridges.sample_bilinear(smoothed, xs, ys) >= cut[todo, None]) | (chunk[None, :] > reach[todo, None])
        if inside is not None:
            bright |= ridges.sample_bilinear(inside, xs, ys) < 0.5  # the rod ends at the edge
        found = bright.any(axis=1)
        first[todo[found]] = done + np.argmax(bright[found], axis=1)
        todo, done, size = todo[~found], done + size, 2 * size
    return first


def _median_along_middle(image, rods, across_px=0.0):
    """Median of ``image`` (bilinear samples) along the middle half of each rod's line, the line
    moved ``across_px`` across itself along its normal (-uy, ux), as :func:`_moved_across` moves
    it; per rod, or with several offsets ``across_px`` (a 1-D array) one row per offset."""
    theta = np.deg2rad(rods["angle_deg"].to_numpy())
    offsets_px = np.asarray(across_px, dtype=float)
    if len(rods) == 0:
        return np.zeros(offsets_px.shape + (0,))
    xs, ys = _middle_positions(rods["x_px"].to_numpy(), rods["y_px"].to_numpy(), np.cos(theta), np.sin(theta),
                               rods["length_px"].to_numpy(), offsets_px.reshape(-1), np.linspace(-0.25, 0.25, 11))
    return _row_medians(ridges.sample_bilinear(image, xs, ys)).reshape(offsets_px.shape + (len(rods),))


@numba.njit(cache=True)
def _middle_positions(x, y, cos, sin, length, offsets_px, steps):
    """Where :func:`_median_along_middle` samples: along each line (centre ``x``, ``y``,
    direction ``cos``, ``-sin``) at ``steps`` times its ``length``, the line moved by each of
    ``offsets_px`` along its normal; x and y (float32), one row per offset and line."""
    xs = np.empty((offsets_px.size * x.size, steps.size), np.float32)
    ys = np.empty_like(xs)
    for o in range(offsets_px.size):
        for r in range(x.size):
            row = o * x.size + r
            moved_x, moved_y = x[r] + offsets_px[o] * sin[r], y[r] + offsets_px[o] * cos[r]
            for k in range(steps.size):
                along = steps[k] * length[r]
                xs[row, k] = moved_x + along * cos[r]
                ys[row, k] = moved_y - along * sin[r]
    return xs, ys


@numba.njit(cache=True)
def _row_medians(samples):
    """The median of each row of ``samples`` (an odd number of values a row, none NaN), in
    their dtype: the value with fewer than half the row below it and more than half at or below."""
    half = samples.shape[1] // 2
    assert samples.shape[1] % 2 == 1
    out = np.empty(samples.shape[0], samples.dtype)
    for r in range(samples.shape[0]):
        for k in range(samples.shape[1]):
            below = 0
            equal = 0
            for m in range(samples.shape[1]):
                below += samples[r, m] < samples[r, k]
                equal += samples[r, m] == samples[r, k]
            if below <= half < below + equal:
                out[r] = samples[r, k]
                break
    return out


def _edge_distance_px(mask, rods):
    """How far (pixels) the middle half of each rod's line lies from the outside of ``mask``
    (infinite without a mask)."""
    if mask is None or rods.empty:
        return np.full(len(rods), np.inf)
    distance_px = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 5)
    return _median_along_middle(np.minimum(distance_px, np.float32(1e6)), rods)


def _min_length_px(diameter_px, length_px):
    """Shortest line kept as a rod: a fraction of the length prior, or a few diameters without one."""
    return MIN_LENGTH_FRACTION * length_px if length_px else MIN_LENGTH_D * diameter_px


def _finish(candidates, diameter_px, length_px):
    """Score candidates, drop fragments, weak lines and duplicates; return the rod table."""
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
        whole = (_looks(rods).to_numpy() == "body") & (column["length_px"] >= WHOLE_ROD_FRACTION * length_px)
    seen_long = column["seen_length_px"] >= _min_length_px(diameter_px, length_px)
    kept = ((seen_long | whole) & (column["support"] >= MIN_SUPPORT) & (column["line_level"] >= MIN_LINE_LEVEL)
            & (column["edge_distance_px"] >= MIN_EDGE_DISTANCE_D * diameter_px))
    rods, seen_long, whole = rods[kept], seen_long[kept], whole[kept]
    if rods.empty:
        return pd.DataFrame(columns=FOUND_COLUMNS, dtype=float)
    # Without the length prior (the calibration's trials) the lines of the bodies are not told
    # apart in the cut: there it took a trial diameter a third of the rods' on a photo at 8 px/D.
    judged = seen_long if seen_long.any() else np.ones(len(rods), bool)
    on_bodies = _looks(rods).to_numpy()[judged] == "body" if length_px else None
    cut = slit_level_cut(rods["line_level"].to_numpy()[judged], on_bodies)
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
    brightness_fit = np.clip(1.0 - (line_level - rod_level) / max(cut - rod_level, 1e-3), 0.0, 1.0)
    sureness = contrast * rods["fill"].to_numpy() * np.sqrt(brightness_fit)
    rods["score"] = np.clip(sureness * length_fit, 0.0, 1.0)
    rods["diameter_px"] = diameter_px
    rods = rods[sureness * whole_fit >= MIN_SCORE]
    rods = _drop_overlaps(rods, diameter_px, length_px, cut)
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
    body = _looks(rods).to_numpy() == "body"
    if not body.any():
        return beside
    lines, i, j = _lines_and_near_pairs(rods, diameter_px)
    half = lines[4]
    for a, b in ((i, j), (j, i)):
        common, across = _common_stretch(*lines, a, b)
        near = (body[a] & _is_parallel(lines[2], lines[3], a, b) & (np.abs(across) >= EXCLUSION_D * diameter_px)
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


def slit_level_cut(line_level, on_bodies=None):
    """Brightness above which a line is a slit of background between two rods, not a rod's line.

    A rod's line, seen through the rod, is dimmer than the clear background (1 after the
    illumination is divided out) and about equally bright on every rod; a slit is the
    background itself. The cut is Otsu's threshold between the two groups, kept between ``SLIT_MARGIN``
    above the rods' level (the lower quartile of all lines) and halfway from it to the background,
    and never above ``MAX_LINE_LEVEL``. Where Otsu's threshold parts rods whose line does not show
    (seen on the dark bodies, ``on_bodies``: per line, whether it was) from the rods' lines
    (:func:`_parts_bodies`), the cut is judged again on the lines above it.
    """
    from skimage.filters import threshold_otsu

    rod_level = float(np.percentile(line_level, 25))
    low, high = rod_level + SLIT_MARGIN, min(0.5 * (rod_level + 1.0), MAX_LINE_LEVEL)
    if len(line_level) < 4 or np.ptp(line_level) < 1e-6:
        return high
    threshold = threshold_otsu(line_level)
    if on_bodies is not None and _parts_bodies(line_level, on_bodies, threshold):
        above = line_level > threshold
        return slit_level_cut(line_level[above], on_bodies[above])
    return float(min(np.clip(threshold, low, max(low, high)), MAX_LINE_LEVEL))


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


def _drop_overlaps(rods, diameter_px, length_px=None, slit_cut=MAX_LINE_LEVEL):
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
    is replaced by the two rods' lines beside it, which are judged again with the others.
    These need the length prior: without it (the calibration's trials, which measure the
    diameter) lines are neither stretched nor moved by one diameter, which would set the
    spacing being measured.
    """
    rods, crossed_by, near = _clash_winners(rods, _rank(rods), diameter_px, _cross)
    # The lines kept stay in rank order, and their near pairs are among those found.
    rods, near = rods[crossed_by < 0].reset_index(drop=True), _near_pairs_kept(near, crossed_by < 0, diameter_px)
    dropped_by = _first_clashes(near, diameter_px, _side_by_side)
    if not length_px:
        return rods[dropped_by < 0]
    rods = _take_longer_ends(rods, dropped_by, diameter_px, length_px)
    rods, moved = _move_beside(rods, dropped_by, diameter_px, slit_cut)
    seams = (dropped_by < 0) & _is_seam(rods, slit_cut)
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
    looks = _looks(rods).to_numpy()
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
    return [_moved_across(seams, sign * 0.5 * diameter_px).assign(line_level=seams[name])
            for sign, name in ((1.0, "level_half_plus"), (-1.0, "level_half_minus"))]


def _looks(rods):
    """The look that saw each line (its ``look`` column; "plain" for a table without one)."""
    return rods["look"] if "look" in rods else pd.Series("plain", index=rods.index)


def _rank(rods):
    """Each line's score times the ``LOOK_RANK`` of the look that saw it (plain without looks)."""
    looks = _looks(rods).to_numpy()
    return rods["score"].to_numpy() * np.select([looks == look for look in LOOK_RANK], list(LOOK_RANK.values()), np.nan)


def _move_beside(rods, dropped_by, diameter_px, slit_cut):
    """Lines of the dark bodies dropped (row ``dropped_by``) by a line at least
    ``BESIDE_MIN_D`` diameters beside them, moved across to one diameter from that line, where
    its level beside it (``level_beside_plus`` or ``_minus``, see :func:`_line_candidates`) is
    a rod's (at least ``MIN_LINE_LEVEL``, at most ``slit_cut``); that level becomes their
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
    looks = _looks(rods).to_numpy()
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
    fits = (beside >= MIN_LINE_LEVEL) & (beside <= slit_cut)
    loser, winner, across, beside = loser[fits], winner[fits], across[fits], beside[fits]
    step = np.sign(across) * diameter_px - across
    rods = rods.copy()
    rods.loc[loser, "x_px"] = x[loser] - step * uy[winner]
    rods.loc[loser, "y_px"] = y[loser] + step * ux[winner]
    rods.loc[loser, "line_level"] = beside
    moved[loser] = True
    return rods, moved


def _take_longer_ends(rods, dropped_by, diameter_px, length_px):
    """Each kept line (``dropped_by`` -1) shorter than ``rodvision.refine.FRAGMENT_FRACTION``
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


def _lines_and_near_pairs(rods, diameter_px):
    """The rods' lines (:func:`rodvision.segments.line_geometry`) and the pairs ``i < j`` (row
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
    """How far apart (pixels) the centres of two lines of :func:`_lines_and_near_pairs` may be
    and the lines still come within a diameter of each other: the longest line, and a diameter."""
    return 2.0 * lines[4].max() + diameter_px


def _near_pairs_kept(near, kept, diameter_px):
    """:func:`_lines_and_near_pairs` of the rows ``kept`` (renumbered from 0), from ``near``,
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
    rods' lines and near pairs (:func:`_lines_and_near_pairs`)."""
    rods = rods.iloc[np.argsort(-rank, kind="stable")].reset_index(drop=True)
    near = _lines_and_near_pairs(rods, diameter_px)
    return rods, _first_clashes(near, diameter_px, clashes), near


def _first_clashes(near, diameter_px, clashes):
    """Per line of ``near`` (lines in decreasing rank and their near pairs ``i < j``, see
    :func:`_lines_and_near_pairs`), the first better line kept that ``clashes`` (a function of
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


def _is_parallel(ux, uy, i, j):
    return np.abs(ux[i] * ux[j] + uy[i] * uy[j]) >= np.cos(np.deg2rad(10.0))


def _common_stretch(x, y, ux, uy, half, i, j):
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
    common, across = _common_stretch(x, y, ux, uy, half, i, j)
    return (_is_parallel(ux, uy, i, j) & (np.abs(across) < EXCLUSION_D * diameter_px)
            & (common >= np.minimum(half[i], half[j]) * 2.0 / 3.0))


def _cross(x, y, ux, uy, half, i, j, diameter_px):
    """Whether lines ``i`` and ``j`` (as in :func:`_side_by_side`), not parallel, cross at
    least ``CROSS_INSET_D`` diameters inside both their ends (a rod whose end touches another's
    side does not count)."""
    dx, dy = x[j] - x[i], y[j] - y[i]
    sine = ux[i] * uy[j] - uy[i] * ux[j]
    parallel = _is_parallel(ux, uy, i, j)
    sine = np.where(parallel, 1.0, sine)
    # The crossing point, as distances from each centre along its own line.
    t_i = (dx * uy[j] - dy * ux[j]) / sine
    t_j = (dx * uy[i] - dy * ux[i]) / sine
    inset_px = CROSS_INSET_D * diameter_px
    return ~parallel & (np.abs(t_i) < half[i] - inset_px) & (np.abs(t_j) < half[j] - inset_px)


def _given(value_px):
    return {"source": "given", "value_px": float(value_px), "spread_px": 0.0}


def check_size_px(name, value):
    """Raise unless a rod size given in pixels is a positive finite number (None: not given)."""
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InputError(f"{name}: must be a number of pixels, got {value!r}")
    if not np.isfinite(value) or value <= 0:
        raise InputError(f"{name}: must be a positive number of pixels, got {value!r}")


def _checked_image(image):
    array = np.asarray(image)
    if array.ndim != 2:
        raise InputError(f"image: must be a 2-D array (grey photo), got {array.ndim} dimension(s)")
    if array.dtype.kind not in "uif" or array.size == 0:
        raise InputError(f"image: must be a non-empty numeric array, got dtype {array.dtype}")
    array = array.astype(np.float32, copy=False)  # no copy of a float32 photo
    if not np.isfinite(array).all():
        raise InputError("image: contains NaN or infinite values")
    if min(array.shape) < 8:
        raise InputError(f"image: too small ({array.shape[1]} x {array.shape[0]} pixels)")
    return array


def _checked_mask(mask, shape):
    if mask is None:
        return None
    mask = np.asarray(mask)
    if mask.shape != shape:
        raise InputError(f"mask: shape {mask.shape} does not match the image {shape}")
    return mask.astype(bool)
