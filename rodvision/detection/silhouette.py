"""Rods with no visible axial line: opaque silhouettes darker than the background.

The photo is divided by its background, and its darkness scaled by the rods' own (measured on
the photo's histogram: Otsu's split, then the mode of the dark side), so that the rods read 1
and the background 0; slits of background between rods, darkened by the blur, are opened
(:func:`slits_opened`). Straight edges of the dark regions (OpenCV's LSD) are the rods' sides.
From each edge the darkness is measured across, inwards, at every half pixel along it: the band
behind the edge is ``W`` wide, ``k = round(W / D)`` rods side by side (touching rods leave no
visible boundary; the band is split by its width); where the band's far side is hidden, the
edge is the side of one rod. Each of the ``k`` lanes is followed along the edge's direction
while it stays dark, to the rod's own ends (a rod of a bundle that sticks out gets its own
length; a lane running on into a rod that lies across its end is cut back to where its band
was last seen free on one side). A lane longer than the length prior (rods end to end, or
touching its ends) gives the rod the prior long that holds the stretch of edge it was seen
from. Every rod is found from several edges: the best scored come first, and a rod whose core
is already covered by those kept is dropped.
"""

import cv2
import numpy as np
import pandas as pd
from scipy import optimize, special

from rodsim.errors import InputError
from rodvision.detection.inputs import check_size_px, checked_image, checked_mask
from rodvision.detection.ridges import noise_sigma, normalise_illumination, sample_bilinear
from rodvision.detection.scoring import FOUND_COLUMNS, MIN_SCORE

#: Background blocks are this fraction of the photo's smaller side (the illumination varies
#: slowly over the photo; rods, even bundles of ten, are narrower than that).
BLOCK_FRACTION = 1.0 / 8.0
MIN_BLOCK_PX = 32
#: The rods must be this many noise sigmas darker than the background to be seen as rods (a
#: photo of noise splits into two classes about 2 sigmas apart).
MIN_DEPTH_NOISE = 8.0
#: Valleys of the darkness narrower than this (diameters) are slits of background between rods
#: (wider ones show their background anyway). The closing moves edges near concave corners in by
#: up to about half this: the edges' lines are fitted to the crossings of the darkness as it is.
SLIT_D = 1.0
#: Half the rods' darkness: the level of a blurred edge's middle.
HALF = 0.5
#: Shortest straight edge taken for a rod's side (diameters): a rod's end is one D long.
MIN_EDGE_D = 1.5
MIN_EDGE_PX = 4.0
#: Widest band split into rods (diameters), and how far past a whole number of diameters a band
#: may be and still count as that many rods side by side.
MAX_BAND_D = 10.5
WIDTH_TOLERANCE_D = 0.3
#: Bands are first measured across out to this (diameters), the rest on reaches this many
#: times longer each time, out to ``MAX_BAND_D``.
FIRST_REACH_D = 2.6
REACH_GROWTH = 4.0
#: A stretch of constant width must run along its edge at least this long (diameters).
MIN_STRETCH_D = 1.0
#: A stretch whose edge strays this far (RMS, diameters) from its fitted line scores half: a
#: rod's side is straight; an edge run on from one rod onto the next at another angle bends.
STRAIGHT_D = 0.1
#: A rod seen on one side only scores this much (less than one whose width is seen: it loses ties).
ONE_SIDED_SCORE = 0.8
#: Step of the samples along and across the edges and lanes (pixels).
STEP_PX = 0.5
#: A lane ends at a gap of background longer than this (diameters): noise may break it shorter.
GAP_D = 0.3
#: The darkness is smoothed over this (diameters) before it is followed (noise).
SMOOTH_D = 0.1
#: Where the rods' lengths are not known, lanes are followed at most this far (diameters).
MAX_LANE_D = 120.0
#: Lanes are first followed this far (diameters), those not ended there on to the full reach.
FIRST_LANE_D = 24.0
#: A rod is a duplicate when this fraction of its core (half a diameter wide, its middle
#: ``CORE_LENGTH`` of its length) lies under rods kept already (a rod crossing another at its
#: middle has a core covered D / L, at most a fifth for the rods of alpha 5 and more).
COVERED_FRACTION = 0.5
CORE_LENGTH = 0.8
#: A lane longer than the length prior by more than this fraction runs on into rods touching
#: its ends (the rods' lengths are measured to about this).
LENGTH_SLACK = 0.1
#: Without the length prior, rods shorter than this (diameters) are pieces, not rods.
MIN_ROD_D = 2.0
#: With it, rods shorter than this fraction of it are pieces.
MIN_ROD_L = 0.4
#: Before D is known, edges are looked for as for rods this wide (pixels): LSD at full scale,
#: edges from 6 pixels long, so that rods from 3 pixels wide are seen.
PROBE_DIAMETER_PX = 4.0
#: The darkness is scaled by its most common value on the rods, which the blur lowers only: the
#: fitted bar is at least about as dark (this keeps a wide blur from trading depth for width).
MIN_FIT_DEPTH = 0.95
#: The bar (on a level background, fitted too: the background's darkness is not quite 0 where
#: the illumination is unevenly divided out) is fitted out to this fraction of its width beyond
#: its sides, and a pixel.
FIT_REACH = 0.5
#: At least this fraction of the dark pixels lies in the rods found on a photo of rods (0.78 to
#: 1.00 on rodsim piles of alpha 5 to 30 at 3 and 5 px/D and on drawn scenes; at most 0.64 on
#: textures of Gaussian blobs 3 to 9 px wide).
MIN_EXPLAINED = 0.72
#: The bands' widths are measured behind at most this many edges, spread over the photo: a
#: thousand bands or so are plenty for the modes and the comb, and the cost stays bounded.
MAX_BAND_EDGES = 2000
#: Widths of single bands are binned this fine (pixels) to find their mode.
WIDTH_BIN_PX = 0.25
#: A width mode counts as the single rods' when it holds at least this fraction of the biggest.
MODE_FRACTION = 0.1
#: The comb of bundle widths (:func:`comb_step_px`): its step is looked for from 0.9 to 1.45
#: times the single rods' width (soft rims and shading narrow a band by up to a third of D,
#: blur widens it a little), on a grid of 0.2 % of it; a width lies on a tooth within 6 % of
#: the single rods' width (the widths' own scatter), and the bundles' teeth must hold a few
#: bands (fewer may be chance widths of other shapes).
COMB_RANGE = (0.9, 1.45)
COMB_GRID = 0.002
COMB_TOOTH = 0.06
COMB_MIN_BANDS = 5
#: Two rims of a rod lie less than a rim's width apart where the rod's middle is lighter (a
#: line 0.1-0.5 D wide between rims a quarter D wide or more): closed over 1.5 of the bands'
#: widths they join, and the bands are then twice as wide, or more (rods side by side are
#: whole rods already, and closing them joins only bundles: single rods keep their width).
RIM_CLOSING = 1.5
RIM_JUMP = 1.5
#: The dark area that rods found are judged to fill (:func:`dark_area`) is closed over this
#: fraction of D: a rod's bright axial line (0.1 to 0.5 D wide) belongs to its body.
LINE_CLOSING_D = 0.6


def find_silhouette_rods(image, diameter_px, length_px=None, mask=None):
    """Find opaque rods, darker than the background, of a known diameter.

    Parameters
    ----------
    image : numpy.ndarray
        2-D photo, rods darker than the background (invert front-lit photos first).
    diameter_px : float
        Rod diameter in pixels.
    length_px : float, optional
        Tip-to-tip rod length in pixels: a lane longer than it gives a rod this long (see
        :func:`_placements`), and rods shorter than ``MIN_ROD_L`` of it are dropped.
    mask : numpy.ndarray of bool, optional
        Where the pile is: outside it is taken for background (a wall, the floor), and only
        rods whose centre lies in it are kept.

    Returns
    -------
    pandas.DataFrame
        Columns ``scoring.FOUND_COLUMNS``: ``x_px``, ``y_px``, ``angle_deg``, ``length_px``,
        ``diameter_px``, ``score`` (0..1: the product of how near the band's width is to a
        whole number of diameters, how straight its edge is, the length against the prior, how
        much of it the edge shows, whether its far side is seen, and ``fill``), ``fill``
        (fraction of the rod's axis that is dark).

    Raises
    ------
    InputError
        A bad photo or size, or a photo with no dark bodies to find.
    """
    check_size_px("diameter_px", diameter_px)
    check_size_px("length_px", length_px)
    image = checked_image(image)
    mask = checked_mask(mask, image.shape)
    raw = dark_bodies(image, mask)
    if mask is not None:
        # No rods outside the pile: a rod lying on the floor or along a wall has its edge there.
        raw[~mask] = 0.0
    darkness = slits_opened(raw, diameter_px)
    sigma_px = max(SMOOTH_D * diameter_px, 0.5)
    smoothed = cv2.GaussianBlur(darkness, (0, 0), sigma_px)
    edges = edge_segments(darkness, diameter_px, mask)
    stretches = band_stretches(smoothed, edges, diameter_px, cv2.GaussianBlur(raw, (0, 0), sigma_px))
    rods = _lane_rods(smoothed, stretches, diameter_px, length_px)
    rods = _covered_dropped(rods, image.shape, diameter_px)
    if mask is not None and len(rods):
        col = np.clip(np.round(rods["x_px"].to_numpy()).astype(int), 0, image.shape[1] - 1)
        row = np.clip(np.round(rods["y_px"].to_numpy()).astype(int), 0, image.shape[0] - 1)
        rods = rods[mask[row, col]]
    return rods[FOUND_COLUMNS].reset_index(drop=True)


def estimate_silhouette_size_px(image, mask=None):
    """Estimate the diameter and length (pixels) of opaque rods darker than the background.

    D from the widths of the straight bands, single rods and bundles of touching rods
    (:func:`band_diameter_px`); L the most common length of the rods then found at that D
    (:func:`silhouette_length_px`).

    Returns
    -------
    diameter_px, length_px : float
    info : dict
        ``diameter`` and ``length``: ``source`` ("auto"), ``value_px``, ``spread_px`` (robust
        standard deviation of the measurements) and ``n_used``.

    Raises
    ------
    InputError
        No rods are seen (a uniform photo, or noise).
    """
    image = checked_image(image)
    mask = checked_mask(mask, image.shape)
    diameter_px, d_spread, d_used = band_diameter_px(image, mask)
    length_px, l_spread, l_used = silhouette_length_px(image, diameter_px, mask)
    info = {"diameter": {"source": "auto", "value_px": diameter_px, "spread_px": d_spread, "n_used": d_used},
            "length": {"source": "auto", "value_px": length_px, "spread_px": l_spread, "n_used": l_used}}
    return diameter_px, length_px, info


def silhouette_length_px(image, diameter_px, mask=None):
    """The rods' length (pixels): the most common length of the rods of single bands filled
    (``fill`` over 0.95) that :func:`find_silhouette_rods` finds at ``diameter_px``, counted by
    number or by length, refined by the median near it.

    Returns
    -------
    length_px, spread_px : float
    n_used : int

    Raises
    ------
    InputError
        The dark regions are not straight bands of the rods' width, or too few rods show whole.
    """
    image = checked_image(image)
    mask = checked_mask(mask, image.shape)
    darkness = dark_bodies(image, mask)
    rods = find_silhouette_rods(image, diameter_px, None, mask)
    explained = _explained_fraction(rods, darkness >= HALF if mask is None else (darkness >= HALF) & mask)
    if explained < MIN_EXPLAINED:
        raise InputError(f"image: the dark regions are not rods ({explained:.0%} of them lie in straight bands "
                         f"of a common width)")
    single = rods[(rods["score"] >= MIN_SCORE) & (rods["fill"] > 0.95)]
    if len(single) < 3:
        raise InputError("image: too few straight dark bands to measure the rods' length on")
    lengths = single["length_px"].to_numpy()
    # The mode counted by number, or by length (pieces of long rods cut at crossings are many,
    # and short), whichever more lengths lie near (whole rods' lengths cluster, pieces' spread).
    modes = [_mode(lengths, max(0.5 * diameter_px, 1.0), weights=weights) for weights in (None, lengths)]
    near = max((lengths[np.abs(lengths - mode) < 0.25 * mode] for mode in modes), key=len)
    return float(np.median(near)), _robust_sd(near), int(near.size)


def _explained_fraction(rods, dark):
    """The fraction of the dark pixels that lie inside the rods found."""
    return float((_footprint(rods, dark.shape) & dark).sum() / max(dark.sum(), 1))


def dark_area_agreement(rods, dark):
    """How well the rods found fill the dark area ``dark`` (bool image; :func:`dark_area`): the
    Dice overlap 2 |rods & dark| / (|rods| + |dark|) of the rods' footprints and it, 0 to 1.
    Rods missed leave dark pixels outside; rods found twice, or on background, cover pixels
    twice or light ones."""
    inside = _footprint(rods, dark.shape)
    return float(2.0 * (inside & dark).sum() / max(int(inside.sum()) + int(dark.sum()), 1))


def dark_area(image, diameter_px, mask=None):
    """The pixels darker than half the rods' darkness (:func:`dark_bodies`), closed over
    ``LINE_CLOSING_D`` diameters (a rod's bright axial line lies inside its body), in ``mask``.

    Raises ``InputError`` as :func:`dark_bodies` does."""
    dark = (dark_bodies(image, mask) >= HALF).astype(np.uint8)
    size = max(3, int(round(LINE_CLOSING_D * diameter_px)) | 1)
    dark = cv2.morphologyEx(dark, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))) > 0
    return dark if mask is None else dark & mask


def _footprint(rods, shape):
    """The pixels (bool image of ``shape``) inside the rods' rectangles."""
    inside = np.zeros(shape, np.uint8)
    for rod in rods.itertuples():
        corners = _polygon_px(rod.x_px, rod.y_px, rod.angle_deg, rod.length_px, rod.diameter_px)
        cv2.fillPoly(inside, [np.round(corners * 16).astype(np.int32)], 1, shift=4)
    return inside.astype(bool)


def dark_bodies(image, mask=None):
    """The photo's darkness scaled by the rods': about 0 on the background, 1 on the rods.

    Raises ``InputError`` when nothing is darker than the background by ``MIN_DEPTH_NOISE``
    noise sigmas.
    """
    block = max(MIN_BLOCK_PX, BLOCK_FRACTION * min(image.shape))
    dark = 1.0 - normalise_illumination(image, block)
    noise = noise_sigma(1.0 - dark)
    values = dark[mask] if mask is not None else dark.ravel()
    split = _otsu(values[::max(1, values.size // 200_000)])
    below = values[values > split]
    depth = _mode(below, max(0.5 * noise, 0.005)) if below.size else 0.0
    if depth < MIN_DEPTH_NOISE * noise or below.size < 0.001 * values.size:
        raise InputError(f"image: no dark bodies stand out of the noise (darkest class {depth:.3g}, "
                         f"noise {noise:.3g} of the background)")
    return (dark / depth).astype(np.float32)


def slits_opened(darkness, diameter_px):
    """The darkness less twice the depth of its valleys narrower than ``SLIT_D`` diameters
    (``2 d - closing(d)``):
    a slit of background between two rods, blurred to less than half the background's light,
    shows as light again, while straight edges and the rods' insides keep their darkness."""
    size = max(3, int(round(SLIT_D * diameter_px)) | 1)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    return (2.0 * darkness - cv2.morphologyEx(darkness, cv2.MORPH_CLOSE, kernel)).astype(np.float32)


def _mode(values, bin_width, weights=None):
    """The most common value (histogram of ``bin_width``, smoothed over three bins; each value
    counted by its weight if given)."""
    counts, edges = np.histogram(values, bins=np.arange(values.min(), values.max() + 2 * bin_width, bin_width),
                                 weights=weights)
    i = int(np.argmax(np.convolve(counts, np.ones(3), mode="same")))
    return float(0.5 * (edges[i] + edges[i + 1]))


def _otsu(values, bins=256):
    """Otsu's threshold of a sample of values."""
    low, high = np.percentile(values, [0.1, 99.9])
    counts, edges = np.histogram(np.clip(values, low, high), bins=bins, range=(low, high + 1e-9))
    centres = 0.5 * (edges[1:] + edges[:-1])
    w0 = np.cumsum(counts)
    w1 = w0[-1] - w0
    m0 = np.cumsum(counts * centres)
    between = (m0 * w0[-1] - w0 * m0[-1]) ** 2 / np.maximum(w0 * w1, 1)
    return float(centres[np.argmax(between)])


def edge_segments(darkness, diameter_px, mask=None):
    """Straight edges of the dark regions: arrays ``x0, y0, ux, uy, length`` with ``(-uy, ux)``
    the normal pointing into the dark side."""
    grey = (255.0 * (1.0 - np.clip(darkness, 0.0, 1.0))).astype(np.uint8)
    # LSD's own smoothing (0.8 scale) loses rods of 3 px; it sees them at full scale.
    lsd = cv2.createLineSegmentDetector(cv2.LSD_REFINE_STD, scale=1.0 if diameter_px < 6 else 0.8)
    found = lsd.detect(grey)[0]
    if found is None:
        return np.zeros((5, 0))
    x0, y0, x1, y1 = found.reshape(-1, 4).T.astype(np.float64)
    length = np.hypot(x1 - x0, y1 - y0)
    keep = length >= max(MIN_EDGE_D * diameter_px, MIN_EDGE_PX)
    if mask is not None:
        row = np.clip(np.rint(0.5 * (y0 + y1)).astype(int), 0, mask.shape[0] - 1)
        col = np.clip(np.rint(0.5 * (x0 + x1)).astype(int), 0, mask.shape[1] - 1)
        keep &= mask[row, col]
    x0, y0, x1, y1, length = x0[keep], y0[keep], x1[keep], y1[keep], length[keep]
    ux, uy = (x1 - x0) / length, (y1 - y0) / length
    # Turn each edge so that its normal (-uy, ux) points into the dark.
    probe = 0.5 * diameter_px
    mx, my = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    inside = sample_bilinear(darkness, mx - uy * probe, my + ux * probe)
    outside = sample_bilinear(darkness, mx + uy * probe, my - ux * probe)
    flip = inside < outside
    x0, y0 = np.where(flip, x1, x0), np.where(flip, y1, y0)
    ux, uy = np.where(flip, -ux, ux), np.where(flip, -uy, uy)
    return np.array([x0, y0, ux, uy, length])


def band_stretches(darkness, edges, diameter_px, raw=None):
    """Stretches of each edge along which the band behind it keeps a width of a whole number of
    diameters: a table of ``x0, y0`` (stretch start on the edge, fitted to the edge's middle
    crossings), ``ux, uy`` (fitted too), ``s_px`` (its length), ``width_px`` (median width),
    ``k`` (rods side by side), ``residual_px`` (RMS distance of the crossings from the line) and
    ``one_sided``: where the band's far side is hidden (by rods touching it at an angle) or not
    a whole number of diameters away, the edge is still a rod's side: a stretch of one rod.
    The edges' lines are fitted to the crossings of ``raw`` where given (see :func:`slits_opened`)."""
    rows = []
    for edge, (along, near, far) in zip(edges.T, _widths_along(darkness, edges, diameter_px, raw=raw)):
        w = far - near
        k = np.rint(w / diameter_px)
        good = np.isfinite(w) & (k >= 1) & (np.abs(w / diameter_px - k) <= WIDTH_TOLERANCE_D)
        one_sided = np.isfinite(near) & ~good & ~(w < (1.0 - WIDTH_TOLERANCE_D) * diameter_px)
        k = np.where(good, k, np.where(one_sided, -1, 0))
        for a, b in _runs(k):
            n = int(k[a])
            span = (b - a) * STEP_PX
            if n == 0 or span < MIN_STRETCH_D * diameter_px:
                continue
            width_px = float(np.median(w[a:b])) if n > 0 else diameter_px
            rows.append(_fitted_stretch(edge, along[a:b], near[a:b], span, width_px, abs(n)) + (n < 0,))
    return pd.DataFrame(rows, columns=["x0", "y0", "ux", "uy", "s_px", "width_px", "k", "residual_px", "one_sided"])


def _fitted_stretch(edge, along, near, span, width_px, k):
    """A stretch's line fitted to its edge's middle crossings ``near`` (offsets from the edge
    found by LSD, at ``along``)."""
    x0, y0, ux, uy, _ = edge
    centred = along - along.mean()
    slope = float(centred @ (near - near.mean()) / max(centred @ centred, 1e-12))
    offset = float(near.mean() - slope * along.mean())
    residual_px = float(np.sqrt(np.mean((near - offset - slope * along) ** 2)))
    nx, ny = -uy, ux
    start = along[0]
    sx, sy = x0 + start * ux + (offset + slope * start) * nx, y0 + start * uy + (offset + slope * start) * ny
    norm = np.hypot(1.0, slope)
    return sx, sy, (ux + slope * nx) / norm, (uy + slope * ny) / norm, span, width_px, k, residual_px


def _widths_along(darkness, edges, diameter_px, max_width_px=None, raw=None):
    """Across each edge, at every ``STEP_PX`` along it: positions ``along`` and the offsets
    (inwards) of the middle crossings of the band's near side (the one nearest the edge; that
    of ``raw`` within ``SLIT_D`` of it, where given and seen) and far side (the first background
    behind it, out to ``MAX_BAND_D`` diameters; NaN beyond)."""
    reach = max_width_px or MAX_BAND_D * diameter_px
    x0, y0, ux, uy, length = edges
    inset = np.minimum(0.25 * diameter_px, 0.25 * length)
    alongs = [np.arange(i, n - i, STEP_PX) for i, n in zip(inset, length)]
    counts = np.array([a.size for a in alongs], dtype=int)
    edge = np.repeat(np.arange(counts.size), counts)
    along = np.concatenate(alongs) if alongs else np.zeros(0)
    near = np.full(along.size, np.nan)
    far = np.full(along.size, np.nan)
    # Most bands are one or two rods wide: those are measured on a short reach first, the rest
    # on reaches growing REACH_GROWTH times (a band's sides, once seen, are where a longer reach
    # sees them).
    todo = np.arange(along.size)
    span = min(reach, FIRST_REACH_D * diameter_px)
    while todo.size:
        for rows in _chunks(todo, int(span / STEP_PX) + 4):
            e, s = edge[rows], along[rows]
            near[rows], far[rows] = _band_sides(darkness, x0[e] + s * ux[e], y0[e] + s * uy[e], ux[e], uy[e],
                                                span, diameter_px)
        todo = todo[np.isnan(far[todo])]
        if span >= reach:
            break
        span = min(reach, REACH_GROWTH * span)
    if raw is not None:
        rows = np.nonzero(np.isfinite(near))[0]
        e, s = edge[rows], along[rows]
        near[rows] = _nearest_rise(raw, x0[e] + s * ux[e], y0[e] + s * uy[e], ux[e], uy[e], near[rows],
                                   SLIT_D * diameter_px)
    bounds = np.cumsum(counts)[:-1]
    return list(zip(alongs, np.split(near, bounds), np.split(far, bounds)))


def _nearest_rise(darkness, px0, py0, ux, uy, guess, reach_px):
    """The crossing from light to dark across edges (as in :func:`_band_sides`) nearest
    ``guess`` within ``reach_px``, or ``guess`` where there is none."""
    offsets = np.arange(-reach_px, reach_px + 1e-9, STEP_PX)
    result = guess.copy()
    for rows in _chunks(guess.size, offsets.size):
        across = guess[rows, None] + offsets[None, :]
        profile = sample_bilinear(darkness, px0[rows, None] - across * uy[rows, None],
                                  py0[rows, None] + across * ux[rows, None])
        dark = profile >= HALF
        rise = ~dark[:, :-1] & dark[:, 1:]
        middle = offsets.size // 2
        first = np.argmin(np.where(rise, np.abs(np.arange(offsets.size - 1) - middle), offsets.size), axis=1)
        local = np.arange(rows.size)
        seen = rise[local, first]
        p0, p1 = profile[local, first], profile[local, first + 1]
        found = guess[rows] - reach_px + STEP_PX * (first + (HALF - p0) / np.where(p1 != p0, p1 - p0, 1e-6))
        result[rows] = np.where(seen, found, guess[rows])
    return result


def _band_sides(darkness, px0, py0, ux, uy, reach, diameter_px):
    """The offsets of the near and far sides of the bands across points ``(px0, py0)`` on
    edges along ``(ux, uy)``, out to ``reach`` (NaN where not seen; no far side without a near one)."""
    out = max(0.5 * diameter_px, 1.0)
    across = np.arange(-out, reach, STEP_PX)
    zero = int(round(out / STEP_PX))
    profile = sample_bilinear(darkness, px0[:, None] - across[None, :] * uy[:, None],
                              py0[:, None] + across[None, :] * ux[:, None])
    dark = profile >= HALF
    rise = ~dark[:, :-1] & dark[:, 1:]
    first = np.argmin(np.where(rise, np.abs(np.arange(across.size - 1) - zero), across.size), axis=1)
    after = ~dark & (np.arange(across.size)[None, :] > first[:, None] + 1)
    last = np.argmax(after, axis=1)
    local = np.arange(px0.size)
    rises = rise[local, first]
    ok = rises & after[local, last]
    near = np.full(px0.size, np.nan)
    far = np.full(px0.size, np.nan)
    near[rises] = _crossing(profile, across, local[rises], first[rises])
    far[ok] = _crossing(profile, across, local[ok], last[ok] - 1)
    return near, far


def _chunks(rows, n_columns, max_samples=2_000_000):
    """``rows`` (indices, or their number) in chunks of at most ``max_samples`` samples (bounds
    the memory)."""
    rows = np.arange(rows) if np.isscalar(rows) else np.asarray(rows)
    size = max(1, max_samples // max(n_columns, 1))
    return [rows[start: start + size] for start in range(0, rows.size, size)]


def _crossing(profile, across, rows, i):
    """Where the profile crosses HALF between samples ``i`` and ``i + 1`` (linear)."""
    p0, p1 = profile[rows, i], profile[rows, i + 1]
    return across[i] + STEP_PX * (HALF - p0) / np.where(p1 != p0, p1 - p0, 1e-6)


def _runs(labels):
    """(start, stop) of the runs of equal values."""
    if labels.size == 0:
        return []
    cut = np.nonzero(np.diff(labels))[0] + 1
    bounds = np.concatenate([[0], cut, [labels.size]])
    return list(zip(bounds[:-1], bounds[1:]))


def _lane_rods(darkness, stretches, diameter_px, length_px):
    """The rods of every lane of every stretch, followed along to their ends."""
    columns = FOUND_COLUMNS
    if stretches.empty:
        return pd.DataFrame(columns=columns, dtype=float)
    st = {name: stretches[name].to_numpy() for name in stretches.columns}
    k = st["k"].astype(int)
    lane_of = np.repeat(np.arange(k.size), k)
    j = np.arange(lane_of.size) - np.repeat(np.cumsum(k) - k, k)
    ux, uy, width = st["ux"][lane_of], st["uy"][lane_of], st["width_px"][lane_of]
    nx, ny = -uy, ux
    spacing = width / k[lane_of]
    off = (j + 0.5) * spacing
    mid = 0.5 * st["s_px"][lane_of]
    lx = st["x0"][lane_of] + mid * ux + off * nx
    ly = st["y0"][lane_of] + mid * uy + off * ny
    # The band's two sides, just outside it: where either shows background, the band is free.
    sides = (-0.5 * diameter_px - off, width + 0.5 * diameter_px - off)
    ends, fill = _followed(darkness, lx, ly, ux, uy, nx, ny, sides, diameter_px, length_px)
    t_plus, t_minus = ends
    s_px, residual = st["s_px"][lane_of], st["residual_px"][lane_of]
    evidence = np.where(st["one_sided"][lane_of].astype(bool), ONE_SIDED_SCORE, 1.0)
    width_fit = 1.0 - np.abs(width / diameter_px - k[lane_of]) / (2 * WIDTH_TOLERANCE_D)
    straight = 1.0 / (1.0 + (residual / (STRAIGHT_D * diameter_px)) ** 2)
    rows = []
    # A lane shorter than its band is wide runs across the rods, from the end of a bundle.
    for i in np.nonzero(t_plus + t_minus >= width)[0]:
        for centre_t, piece in _placements(t_minus[i], t_plus[i], 0.5 * s_px[i], length_px):
            length_fit = min(1.0, piece / length_px) if length_px else 1.0
            seen = min(1.0, s_px[i] / piece)
            score = evidence[i] * width_fit[i] * straight[i] * length_fit * (0.5 + 0.5 * seen) * fill[i]
            rows.append((lx[i] + centre_t * ux[i], ly[i] + centre_t * uy[i], _angle_deg(ux[i], uy[i]), piece,
                         spacing[i], score, fill[i]))
    rods = pd.DataFrame(rows, columns=columns)
    shortest = MIN_ROD_L * length_px if length_px else MIN_ROD_D * diameter_px
    return rods[(rods["length_px"] >= shortest) & (rods["score"] >= MIN_SCORE)]


def _followed(darkness, lx, ly, ux, uy, nx, ny, sides, diameter_px, length_px):
    """Follow lanes from ``(lx, ly)`` both ways along ``(ux, uy)`` while they stay dark: the
    distances to their ends (``t_plus``, ``t_minus``, pixels) and the fraction of their samples
    up to the ends that are dark."""
    reach = 1.5 * length_px if length_px else MAX_LANE_D * diameter_px
    gap = max(int(round(GAP_D * diameter_px / STEP_PX)), 1)
    ends, dark, seen = [], np.zeros(lx.size), np.zeros(lx.size)
    for sign in (1.0, -1.0):
        t = np.zeros(lx.size)
        todo = np.arange(lx.size)
        # Most lanes end within FIRST_LANE_D: only the others are followed on to the full reach.
        for span in (min(reach, FIRST_LANE_D * diameter_px), reach):
            steps = np.arange(0.0, span, STEP_PX)
            going = []
            for rows in _chunks(todo, 3 * steps.size):
                px = lx[rows, None] + sign * steps[None, :] * ux[rows, None]
                py = ly[rows, None] + sign * steps[None, :] * uy[rows, None]
                values = sample_bilinear(darkness, px, py)
                lane = values >= HALF
                free = np.zeros(lane.shape, bool)
                for side in sides:
                    free |= sample_bilinear(darkness, px + (side[rows] * nx[rows])[:, None],
                                            py + (side[rows] * ny[rows])[:, None]) < HALF
                end, ended = _lane_ends(lane, free, gap)
                last = span >= reach
                done = rows if last else rows[ended]
                end, lane, values = (end, lane, values) if last else (end[ended], lane[ended], values[ended])
                t[done] = _ends_px(values, end)
                dark[done] += (lane & (np.arange(steps.size)[None, :] <= end[:, None])).sum(axis=1)
                seen[done] += end + 1
                going.append(rows if last else rows[~ended])
            todo = np.concatenate(going) if going else todo[:0]
            if span >= reach:
                break
        ends.append(t)
    return ends, dark / seen


def _placements(t_minus, t_plus, half_span_px, length_px):
    """The rod ``(centre, length)`` of a lane dark from ``-t_minus`` to ``t_plus`` about the
    middle of the stretch it was seen from (``+-half_span_px``): the lane itself, or, where the
    lane is longer than the length prior (it runs on into rods touching its ends), a rod the
    prior long that holds the stretch: flush with an end of the lane if that holds it, else
    centred on it."""
    total = t_plus + t_minus
    if not length_px or total <= (1.0 + LENGTH_SLACK) * length_px:
        return [(0.5 * (t_plus - t_minus), total)]
    starts = np.array([-t_minus, t_plus - length_px])
    margin = np.minimum(-half_span_px - starts, starts + length_px - half_span_px)
    start = starts[np.argmax(margin)] if margin.max() >= 0 else -0.5 * length_px
    start = min(max(start, -t_minus), t_plus - length_px)
    return [(start + 0.5 * length_px, length_px)]


def _ends_px(values, end):
    """Distances (pixels) from the lanes' starts (rows of ``values``) to where their darkness
    falls through HALF after samples ``end`` (linear between the samples)."""
    rows = np.arange(end.size)
    after = np.minimum(end + 1, values.shape[1] - 1)
    v0, v1 = values[rows, end], values[rows, after]
    falls = (end + 1 < values.shape[1]) & (v1 < HALF)
    return (end + np.where(falls, (v0 - HALF) / np.maximum(v0 - v1, 1e-6), 0.0)) * STEP_PX


def _lane_ends(lane, free, gap):
    """Index of each lane's (row's) last dark sample from its start, past gaps of up to ``gap``
    samples, cut back to its last sample where the band was free if the lane ends where it is
    not (into a rod lying across its end, the band's sides are both dark up to the lane's end);
    and whether the lane ended (a gap longer than ``gap`` before the last sample)."""
    n = lane.shape[1]
    index = np.arange(n)[None, :]
    light = np.cumsum(~lane, axis=1)
    padded = np.concatenate([np.zeros((lane.shape[0], 1), light.dtype), light], axis=1)
    long_gap = padded[:, gap + 1:] - padded[:, : n - gap] == gap + 1
    stop = np.where(long_gap.any(axis=1), np.argmax(long_gap, axis=1), n)
    end = np.where(lane & (index < stop[:, None]), index, 0).max(axis=1)
    last_free = np.where(free & lane & (index <= end[:, None]), index, -1).max(axis=1)
    near_end = (index >= end[:, None] - gap) & (index <= end[:, None])
    cut = (last_free >= 0) & ~(free & near_end).any(axis=1)
    return np.where(cut, last_free, end), stop < n


def _angle_deg(ux, uy):
    """Angle as seen (counter-clockwise, y down) in (-90, 90] of a direction."""
    angle = np.degrees(np.arctan2(-uy, ux))
    return float((angle + 90.0) % 180.0 - 90.0) if angle != 90.0 else 90.0


def _covered_dropped(rods, shape, diameter_px):
    """Best first, drop the rods whose core lies mostly under rods kept before them."""
    if rods.empty:
        return rods
    rods = rods.sort_values(["score", "length_px"], ascending=False, kind="stable").reset_index(drop=True)
    cover = np.zeros(shape, np.uint8)
    core = np.zeros(shape, np.uint8)
    kept = []
    for i, rod in enumerate(rods.itertuples()):
        poly = _polygon_px(rod.x_px, rod.y_px, rod.angle_deg, CORE_LENGTH * rod.length_px, 0.5 * diameter_px)
        x0, y0 = np.maximum(np.floor(poly.min(axis=0)).astype(int) - 1, 0)
        x1, y1 = np.minimum(np.ceil(poly.max(axis=0)).astype(int) + 2, (shape[1], shape[0]))
        if x1 <= x0 or y1 <= y0:
            continue
        window = core[y0:y1, x0:x1]
        window[:] = 0
        cv2.fillPoly(window, [np.round((poly - (x0, y0)) * 16).astype(np.int32)], 1, shift=4)
        n = int(window.sum())
        if n and (cover[y0:y1, x0:x1][window > 0].sum() > COVERED_FRACTION * n):
            continue
        kept.append(i)
        full = _polygon_px(rod.x_px, rod.y_px, rod.angle_deg, rod.length_px, rod.diameter_px)
        cv2.fillPoly(cover, [np.round(full * 16).astype(np.int32)], 1, shift=4)
    return rods.iloc[kept]


def _polygon_px(x_px, y_px, angle_deg, length_px, width_px):
    a = np.deg2rad(angle_deg)
    u = np.array([np.cos(a), -np.sin(a)])
    n = np.array([np.sin(a), np.cos(a)])
    c = np.array([x_px, y_px])
    hl, hw = 0.5 * length_px, 0.5 * width_px
    return np.array([c - hl * u - hw * n, c + hl * u - hw * n, c + hl * u + hw * n, c - hl * u + hw * n])


def band_widths_px(darkness, mask=None):
    """The widths (pixels) of the straight dark bands behind the straight edges, measured
    across at half the darkness where they keep a constant width, each with the length it
    holds it over (its weight), and the bands themselves (``(edge, along, centre offset)``).

    Raises ``InputError`` where fewer than three bands are seen."""
    edges = edge_segments(darkness, PROBE_DIAMETER_PX, mask)
    edges = edges[:, ::max(1, -(-edges.shape[1] // MAX_BAND_EDGES))]  # every k-th: at most MAX_BAND_EDGES
    smoothed = cv2.GaussianBlur(darkness, (0, 0), 0.5)
    values, weights, bands = [], [], []
    for e, (along, near, far) in enumerate(_widths_along(smoothed, edges, PROBE_DIAMETER_PX,
                                                         max_width_px=0.25 * min(darkness.shape))):
        w = far - near
        seen = np.isfinite(w)
        if seen.sum() < 4:
            continue
        middle = float(np.median(w[seen]))
        steady = seen & (np.abs(w - middle) <= max(0.1 * middle, 0.5))
        # A band is steady where its far side runs parallel to the edge for most of it.
        if steady.sum() >= 0.6 * seen.sum() and steady.sum() * STEP_PX >= middle:
            values.append(float(np.median(w[steady])))
            weights.append(steady.sum() * STEP_PX)
            bands.append((edges[:, e], along[steady], 0.5 * (near + far)[steady]))
    if len(values) < 3:
        raise InputError("image: too few straight dark bands to measure the rods' width on")
    return np.array(values), np.array(weights), bands


def band_diameter_px(image, mask=None, join_rims=True):
    """The rod diameter (pixels) from the widths of the photo's straight dark bands, single
    rods and bundles of touching rods alike (:func:`comb_step_px`), without a first guess.

    Where the rods' dark rims show as two bands beside a lighter middle (a line, or a body
    paler than its rims), the bands are the rims': the darkness closed over ``RIM_CLOSING``
    bands' widths joins the two rims of each rod, and where its bands are at least
    ``RIM_JUMP`` times as wide, they are the rods'. With ``join_rims`` false, the bands as they
    show (half the work).

    Returns
    -------
    diameter_px, spread_px : float
    n_used : int
        The bands that went into it.

    Raises
    ------
    InputError
        No dark bodies stand out, or too few straight bands show.
    """
    image = checked_image(image)
    mask = checked_mask(mask, image.shape)
    darkness = dark_bodies(image, mask)
    found = _band_width_px(darkness, mask)
    if not join_rims:
        return found
    size = max(3, int(round(RIM_CLOSING * found[0])) | 1)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    # the closing is measured where its kernel stays in the mask: at the mask's edge it draws
    # thin straight bands of its own along it
    inside = None if mask is None else cv2.erode(mask.astype(np.uint8), kernel).astype(bool)
    try:
        joined = _band_width_px(cv2.morphologyEx(darkness, cv2.MORPH_CLOSE, kernel), inside)
    except InputError:
        return found
    return joined if joined[0] >= RIM_JUMP * found[0] else found


def _band_width_px(darkness, mask):
    """D from the widths behind the straight edges (:func:`band_widths_px`): the smallest
    common mode of the band widths is that of single rods; where bundles of touching rods show
    too, D is the step between the widths of bundles of k and k + 1 rods (:func:`comb_step_px`:
    the rim's softness and the blur narrow every band alike, so the step is the rods' full
    width); where they do not, the width of a blurred bar fitted to the single bands' mean
    profile across (see :func:`_fitted_width_px`)."""
    values, weights, bands = band_widths_px(darkness, mask)
    counts, edges_px = np.histogram(values, bins=np.arange(0.0, values.max() + 2 * WIDTH_BIN_PX, WIDTH_BIN_PX),
                                    weights=weights)
    counts = np.convolve(counts, np.ones(5) / 5, mode="same")
    peaks = np.nonzero((counts >= MODE_FRACTION * counts.max()) & (counts >= np.roll(counts, 1))
                       & (counts >= np.roll(counts, -1)))[0]
    first = 0.5 * (edges_px[peaks[0]] + edges_px[peaks[0] + 1])
    near = np.abs(values - first) < max(0.2 * first, 0.5)
    if not near.any():
        raise InputError("image: the straight dark bands have no common width")
    half_width_px = float(np.average(values[near], weights=weights[near]))
    step = comb_step_px(values, weights, half_width_px)
    if step is not None:
        return step[0], step[1], step[2]
    singles = [band for band, is_single in zip(bands, near) if is_single]
    diameter_px = _fitted_width_px(darkness, singles, half_width_px)
    spread = _robust_sd(values[near]) * diameter_px / half_width_px
    return diameter_px, spread, int(near.sum())


def comb_step_px(values, weights, single_px):
    """The rods' full width from the widths of bands of 1, 2, ... touching rods: bands of k
    rods are ``k D + c`` wide (``c`` the narrowing by the rims' softness and the blur, the same
    on every band), so the widths lie on a comb of step D whose first tooth is the single
    rods' width ``single_px``.

    The step is the one (from ``COMB_RANGE`` times ``single_px``) that puts the most weight of
    the wider bands within ``COMB_TOOTH`` of a tooth; then D and ``c`` are fitted by least
    squares to the teeth's mean widths (each weighed by the square root of its weight).

    Returns
    -------
    (diameter_px, spread_px, n_used) or None
        None where fewer than ``COMB_MIN_BANDS`` bands of two or more rods lie on its teeth.
    """
    tooth_px = COMB_TOOTH * single_px
    steps = np.arange(COMB_RANGE[0], COMB_RANGE[1], COMB_GRID) * single_px
    k = np.round((values[None, :] - single_px) / steps[:, None]) + 1.0
    residual = values[None, :] - single_px - (k - 1.0) * steps[:, None]
    wide = (k >= 2) & (k <= MAX_BAND_D)
    scores = (wide * weights[None, :] * np.exp(-0.5 * (residual / tooth_px) ** 2)).sum(axis=1)
    best = int(np.argmax(scores))
    k, on_tooth = k[best], np.abs(residual[best]) <= 2.0 * tooth_px
    if (wide[best] & on_tooth).sum() < COMB_MIN_BANDS:
        return None
    teeth = np.unique(k[on_tooth & (k <= MAX_BAND_D)])
    tooth_weight = np.array([weights[on_tooth & (k == t)].sum() for t in teeth])
    tooth_mean = np.array([np.average(values[on_tooth & (k == t)], weights=weights[on_tooth & (k == t)]) for t in teeth])
    slope, intercept = np.polyfit(teeth, tooth_mean, 1, w=np.sqrt(tooth_weight))
    used = on_tooth & (k <= MAX_BAND_D)
    spread = _robust_sd(values[used] - intercept - k[used] * slope)
    return float(slope), spread, int(used.sum())


def _fitted_width_px(darkness, bands, width_px):
    """The width of a bar blurred by a Gaussian fitted to the median profile across single
    bands (``(edge, along, centre offset)``): their width at half the darkness is wider than the
    rod where the blur lowers the middle of thin rods (the darkness is scaled by that middle)."""
    reach = (0.5 + FIT_REACH) * width_px + 1.0
    across = np.arange(-reach, reach + 1e-9, 0.5 * STEP_PX)
    stacks = []
    for (x0, y0, ux, uy, _), along, centre in bands:
        offset = centre[:, None] + across[None, :]
        stacks.append(sample_bilinear(darkness, x0 + along[:, None] * ux - offset * uy,
                                      y0 + along[:, None] * uy + offset * ux))
    profile = np.median(np.concatenate(stacks), axis=0)

    def bar(x, base, depth, width, sigma):
        return base + depth * (special.ndtr((x + 0.5 * width) / sigma) - special.ndtr((x - 0.5 * width) / sigma))

    if width_px <= 0.2:  # no bar to fit: under a pixel, the sigma bounds would cross
        return width_px
    try:
        (_, _, width, _), _ = optimize.curve_fit(
            bar, across, profile, p0=(0.0, 1.0, width_px, min(0.2 * width_px + 0.3, width_px)),
            bounds=([-0.5, MIN_FIT_DEPTH, 0.5 * width_px, 0.1], [0.5, 5.0, 1.5 * width_px, width_px]))
    except RuntimeError:
        return width_px
    return float(width)


def _robust_sd(values):
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return float("nan")
    return float(1.4826 * np.median(np.abs(values - np.median(values))))
