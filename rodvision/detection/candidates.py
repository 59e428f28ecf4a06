"""Candidate lines: every line the detector sees in a photo, before scoring.

A Hessian ridge filter at a scale set by the rod diameter (:mod:`rodvision.detection.ridges`), ridge
points grouped into segments (:mod:`rodvision.detection.segments`) and chained into rods
(:mod:`rodvision.detection.refine`). Thin rods are upsampled and looked at three times (as they are,
averaged along the rods, and at their dark bodies); large photos are processed in overlapping tiles.
Each candidate carries the measurements that scoring and overlap resolution judge (line level,
levels beside the line, distance from the region's edge).
"""

import cv2
import numpy as np
import pandas as pd

from rodvision.detection import refine, ridges, segments


#: Photos of more pixels than a square this many pixels wide (of the filter's grid) are processed
#: in tiles with cores that wide (see :func:`rod_candidates`).
TILE_CORE_PX = 2048
#: Illumination is estimated over blocks of this many diameters (at least).
BACKGROUND_BLOCK_D = 8.0
#: Hysteresis on ridge strength, in units of the strength white noise alone gives.
LOW_NOISE_UNITS = 1.5
HIGH_NOISE_UNITS = 3.0
#: A line's centre must be brighter than the smoothed image D/3 either side by this many
#: noise standard deviations (of the smoothed image).
FLANK_NOISE_UNITS = 0.5
#: Within this many diameters of the floor, on photos of thin rods with a length prior, a ridge
#: point of a line along the floor needs a dark rim on its lower side only
#: (:func:`rodvision.detection.ridges.ridge_points`): below the floor the photo is mirrored, so a rod lying
#: on it has a dark band twice as wide below, its line's centre shifts towards the upper, narrow
#: rim, and that rim blurs into the background at 3 px/D. (Along the walls, where the mirrored
#: wall leaves a dark seam, one rim joined the lines of rods standing on one another there.)
ONE_RIM_EDGE_D = 1.0
#: Rods shorter than this fraction of the length prior are fragments, not rods.
MIN_LENGTH_FRACTION = 0.4
#: Without a length prior, lines shorter than this many diameters are not kept.
MIN_LENGTH_D = 3.0
#: On photos of thin rods, with a length prior, a line crossing the edge of the region looked
#: at by this many degrees or more is cut there (:func:`_clip_to_mask`).
MIN_CROSSING_DEG = 10.0
#: With a length prior, on thin rods (under ``SIZED_BODY_RING_BELOW_PX``), the look at the dark
#: bodies compares each pixel's disc with a ring out to this many diameters
#: (:func:`rodvision.detection.ridges.body_darkness`), not one: out to one diameter the ring takes in the
#: bright line of a neighbour touching the rod as soon as the diameter given is a few per cent
#: too large, as the calibration measures it on blurred photos of thin rods (docs/decisions.md).
SIZED_BODY_RING_D = 0.9
#: Rods thinner than this (pixels of the photo) are looked at with ``SIZED_BODY_RING_D``: those
#: that the integer zoom ceil(8 / D), for which it was tuned, upsampled 3 times or more.
SIZED_BODY_RING_BELOW_PX = 0.5 * ridges.MIN_FILTER_DIAMETER_PX
#: The line level is also measured this many diameters across each line, along its normal
#: (see :func:`median_along_middle`): one diameter out, where a neighbour in a bundle lies
#: (:func:`_move_beside`); half a diameter and three quarters out, where the axes and the outer
#: rims of two rods lie if the line is the seam between them (:func:`_is_seam`).
BESIDE_OFFSETS_D = {"level_beside_plus": 1.0, "level_beside_minus": -1.0, "level_half_plus": 0.5,
                    "level_half_minus": -0.5, "level_rim_plus": 0.75, "level_rim_minus": -0.75}
#: A line seen on the dark rod bodies is stretched along its axis while the photo there stays
#: darker than its line level plus this fraction of the way to the background (see
#: :func:`_extend_to_dark_extent`).
DARK_FRACTION = 0.25

def rod_candidates(image, diameter_px, length_px=None, mask=None, bodies=False, body_look=True):
    """Every line the detector sees, before scoring (see :func:`rodvision.detection.refine.rods_from_chains`).

    With ``bodies`` the photo is looked at three times (:func:`_views`: as it is, averaged
    along the rods, and at the dark bodies) whatever the rods' width; else only thin rods are.
    Without ``body_look`` the look at the dark bodies is left out (for a caller that would drop
    its lines).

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
        return _tile_candidates(image, diameter_px, length_px, mask, bodies, body_look)
    overlap_px = int(np.ceil((length_px or 0.0) / 2.0 + 3.0 * diameter_px + BACKGROUND_BLOCK_D * diameter_px))
    found = []
    for top in range(0, height, core_px):
        for left in range(0, width, core_px):
            rows = slice(max(top - overlap_px, 0), min(top + core_px + overlap_px, height))
            cols = slice(max(left - overlap_px, 0), min(left + core_px + overlap_px, width))
            tile = _tile_candidates(image[rows, cols], diameter_px, length_px, None if mask is None else mask[rows, cols],
                                    bodies, body_look)
            tile["x_px"] += cols.start
            tile["y_px"] += rows.start
            in_core = tile["x_px"].between(left - 0.5, left + core_px - 0.5, inclusive="left") & tile["y_px"].between(
                top - 0.5, top + core_px - 0.5, inclusive="left")
            found.append(tile[in_core])
    return pd.concat(found, ignore_index=True)


def _tile_candidates(image, diameter_px, length_px, mask, bodies=False, body_look=True):
    """:func:`rod_candidates` on one piece of photo, each with the distance of its line from the
    edge of ``mask`` (``edge_distance_px``, see :func:`_edge_distance_px`)."""
    found = _tile_lines(image, diameter_px, length_px, mask, bodies, body_look)
    found["edge_distance_px"] = _edge_distance_px(mask, found)
    return found


def _tile_lines(image, diameter_px, length_px, mask, bodies=False, body_look=True):
    """The lines of :func:`_tile_candidates`: looked for on the photo upsampled first if the
    rods are thin (:func:`rodvision.detection.ridges.upsample_for_filter`), and with three looks
    there or with ``bodies`` (two without ``body_look``)."""
    block_px = _background_block_px(diameter_px, length_px)
    big, big_mask, zoom = ridges.upsample_for_filter(image, diameter_px, mask)
    if zoom == 1 and not bodies:
        normalised = ridges.normalise_illumination(image, block_px)
        return _line_candidates(normalised, ridges.noise_sigma(normalised), None, diameter_px, length_px, mask)
    # The noise is that of the photo's own pixels (upsampling correlates neighbours).
    noise = ridges.noise_sigma(ridges.normalise_illumination(image, block_px))
    sizes = (diameter_px * zoom, None if length_px is None else length_px * zoom)
    ring_d = SIZED_BODY_RING_D if length_px and diameter_px < SIZED_BODY_RING_BELOW_PX else 1.0
    inside = _inside_px(big_mask) if length_px else None  # the same for every look
    found = pd.concat([_line_candidates(*view, *sizes, big_mask, zoom, inside).assign(look=look)
                       for look, view in _views(ridges.normalise_illumination(big, block_px * zoom), noise,
                                                sizes[0], zoom, ring_d, body_look).items()], ignore_index=True)
    return _on_photo_grid(found, zoom)


def _on_photo_grid(found, zoom):
    """Lines found on a grid upsampled ``zoom`` times, in the photo's pixels."""
    # Pixel centres: original x maps to zoom * x + (zoom - 1) / 2 on the upsampled grid.
    for name in ("x_px", "y_px"):
        found[name] = (found[name] - 0.5 * (zoom - 1)) / zoom
    for name in ("length_px", "seen_length_px", "residual_px"):
        found[name] = found[name] / zoom
    found["strength"] = found["strength"] * zoom**2
    return found


def body_axes(normalised, diameter_px, mask=None):
    """The axes of the rods' dark bodies on an illumination-normalised photo, whatever their
    bright line does (:func:`rodvision.detection.ridges.body_darkness`, no length prior), in the
    photo's pixels: what :func:`rodvision.detection.detect.learn_look` samples the cross-section across."""
    big, big_mask, zoom = ridges.upsample_for_filter(normalised, diameter_px, mask)
    body_noise = ridges.noise_sigma(normalised) / (0.5 * np.sqrt(np.pi) * diameter_px)
    found = _line_candidates(ridges.body_darkness(big, diameter_px * zoom), body_noise, big, diameter_px * zoom, None,
                             big_mask, zoom)
    return _on_photo_grid(found, zoom) if zoom > 1 else found


def _inside_px(mask):
    """The distance (pixels, float32) of each pixel of ``mask`` from its outside, or None
    without a mask."""
    return None if mask is None else cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 5)


def _views(normalised, noise, diameter_px, zoom, ring_d=1.0, body_look=True):
    """The looks (keys of ``LOOK_RANK``) at a photo of thin rods upsampled ``zoom`` times.

    Thin lines lie on few pixels: the photo is looked at as it is ("plain"); averaged along the
    rods ("along", :func:`rodvision.detection.ridges.smooth_along_lines`: weak lines show up, the noise
    falls by about the square root of the photo pixels averaged); and, averaged so, at the rods'
    dark bodies ("body", :func:`rodvision.detection.ridges.body_darkness` with its ring out to ``ring_d``
    diameters, brightest on each rod's axis: for lines too weak to see; left out without
    ``body_look``). The overlap exclusion keeps the best of a clash.

    Returns
    -------
    dict
        Per look: the image to find lines on, its pixel noise, and the image whose brightness
        along a line is its line level (None: the same image).
    """
    along = ridges.smooth_along_lines(normalised, diameter_px)
    along_noise = noise / np.sqrt(2.0 * ridges.ALONG_SMOOTHING_D * diameter_px / zoom + 1.0)
    body_noise = along_noise / (0.5 * np.sqrt(np.pi) * diameter_px / zoom)
    views = {"plain": (normalised, noise, None), "along": (along, along_noise, None)}
    if body_look:
        views["body"] = (ridges.body_darkness(along, diameter_px, ring_d), body_noise, along)
    return views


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
    (:func:`median_along_middle`; only :func:`_move_beside` and :func:`_is_seam`, which need the prior,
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
                                   min_length_px(diameter_px, length_px), ridges.flank_px(diameter_px, zoom))
    if inside is not None:
        rods = _clip_to_mask(rods, inside)
    rods["seen_length_px"] = rods["length_px"]
    smoothed_level = field_.smoothed
    if level_image is not None:
        smoothed_level = ridges.smooth(level_image, sigma_px)
        rods["line_level"] = median_along_middle(smoothed_level, rods)
    if length_px and zoom > 1:
        rods = _extend_to_dark_extent(smoothed_level, rods, length_px, inside)
    if length_px:
        offsets_px = np.array(list(BESIDE_OFFSETS_D.values())) * diameter_px
        for name, level in zip(BESIDE_OFFSETS_D, median_along_middle(smoothed_level, rods, offsets_px)):
            rods[name] = level
    return rods


def _clip_to_mask(rods, inside):
    """Each line that crosses the edge of the region looked at (at ``MIN_CROSSING_DEG`` or
    more), cut where it leaves the region. ``inside``: the distance (pixels, float32) from the
    outside of the region, 0 outside.

    A rod touching a wall ends there; beyond it, on the photo mirrored outside the cell
    (:func:`rodvision.detection.pile_region.mirror_outside_cell`), lies its mirror image, so its line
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
    score judge (:func:`score_candidates`): a line across a bundle of rods is dark all along too, and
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
    back, front = (steps[first_bright_steps(smoothed, inside, x, y, sign * ux, sign * uy, 0.5 * length, steps, cut, reach)]
                   - 1.0 for sign in (-1.0, 1.0))
    stretch = (back < reach) & (front < reach) & (back + front <= reach)
    back, front = np.where(stretch, back, 0.0), np.where(stretch, front, 0.0)
    return rods.assign(x_px=x + 0.5 * (front - back) * ux, y_px=y + 0.5 * (front - back) * uy,
                       length_px=length + back + front)


def first_bright_steps(smoothed, inside, x, y, ux, uy, start, steps, cut, reach):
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


def median_along_middle(image, rods, across_px=0.0):
    """Median of ``image`` (bilinear samples) along the middle half of each rod's line, the line
    moved ``across_px`` across itself along its normal (-uy, ux), as :func:`moved_across` moves
    it; per rod, or with several offsets ``across_px`` (a 1-D array) one row per offset."""
    theta = np.deg2rad(rods["angle_deg"].to_numpy())
    offsets_px = np.asarray(across_px, dtype=float)
    if len(rods) == 0:
        return np.zeros(offsets_px.shape + (0,))
    cos, sin = np.cos(theta), np.sin(theta)
    moved_x = rods["x_px"].to_numpy() + offsets_px.reshape(-1, 1) * sin  # one row per offset
    moved_y = rods["y_px"].to_numpy() + offsets_px.reshape(-1, 1) * cos
    along = rods["length_px"].to_numpy()[:, None] * np.linspace(-0.25, 0.25, 11)  # one row per rod
    xs = (moved_x[..., None] + along * cos[:, None]).astype(np.float32)
    ys = (moved_y[..., None] - along * sin[:, None]).astype(np.float32)
    # an odd number of samples: each median is one of them
    return np.median(ridges.sample_bilinear(image, xs, ys), axis=2).reshape(offsets_px.shape + (len(rods),))


def _edge_distance_px(mask, rods):
    """How far (pixels) the middle half of each rod's line lies from the outside of ``mask``
    (infinite without a mask)."""
    if mask is None or rods.empty:
        return np.full(len(rods), np.inf)
    distance_px = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 5)
    return median_along_middle(np.minimum(distance_px, np.float32(1e6)), rods)


def min_length_px(diameter_px, length_px):
    """Shortest line kept as a rod: a fraction of the length prior, or a few diameters without one."""
    return MIN_LENGTH_FRACTION * length_px if length_px else MIN_LENGTH_D * diameter_px
