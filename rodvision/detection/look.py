"""What a rod looks like in one photo, learned from the photo itself.

:func:`is_front_lit` and :func:`look_at_diameter` measure, without any model of the camera (and
:func:`rodvision.detection.detect.learn_look` calls both, with the diameter calibrated between):

- the polarity: rods darker than the background (backlit), or lighter than a dark background
  (front-lit: then the detector works on the photo turned over, :func:`working_image`);
- the background level and the pixel noise;
- the rods' cross-section, sampled across the axes of the dark bodies found at the rod
  diameter (:func:`rodvision.detection.ridges.body_darkness`), aligned on the axis, folded and
  averaged: the body level at the rims, whether a bright axial line shows, its peak above the
  body and its width (full width at half maximum), and the softness of the rims (the width of
  the climb back to the background at the rod's edge).

From those it names the look's ``kind``: "line" (a bright axial line shows), "body" (a dark
body whose line is too weak to follow) or "silhouette" (an opaque body, no line).
"""

import dataclasses
from dataclasses import asdict, dataclass

import cv2
import numpy as np

from rodsim.errors import InputError
from rodvision.detection import ridges
from rodvision.detection.candidates import body_axes, rod_candidates
from rodvision.detection.levels import MIN_LINE_LEVEL, SLIT_MARGIN
from rodvision.detection.silhouette import band_diameter_px
from rodvision.detection.windows import busiest_window

#: The kinds of look, and the value of ``look`` that lets the detector learn it
#: (:func:`rodvision.detection.detect.learn_look`).
KINDS = ("line", "body", "silhouette")
AUTO = "auto"
#: The photo is judged for polarity in square blocks this many pixels wide (a few rods each,
#: so that most hold background).
POLARITY_BLOCK_PX = 48
#: At most this many blocks are judged, spread over the photo: plenty for the medians and means
#: over blocks, and the cost does not grow with the photo.
MAX_POLARITY_BLOCKS = 160
#: The reach of OpenCV's Gaussian kernel of sigma 1 on float images (9 taps): a block blurred with
#: this margin about it is as the whole photo blurred.
SMOOTHING_REACH_PX = 4
#: A level counts as darker or lighter than a block's most common level beyond this many
#: pixel-noise units (of the photo smoothed over a pixel), or ``POLARITY_MIN_STEP`` of it.
POLARITY_NOISE_UNITS = 4.0
POLARITY_MIN_STEP = 0.02
#: A photo is front-lit when in most blocks almost nothing (under ``FRONT_DARK_FRACTION``)
#: is darker than the most common level, the darker pixels are under ``FRONT_RATIO`` of the
#: lighter ones over the photo, and its darkest pixels lie within ``FRONT_DEPTH_NOISE`` noise
#: units of that level (a backlit rod's rims lie well below its background, even where its
#: bright line outshines it).
FRONT_DARK_FRACTION = 0.02
FRONT_RATIO = 0.6
FRONT_DEPTH_NOISE = 6.0
#: Dense piles: split at Otsu's level, the background is left in pockets between the rods, the
#: rods forming a network. The levels then decide when one phase holds ``POCKET_RATIO`` times as
#: many pockets (of ``MIN_POCKET_PX`` pixels or more, inside a tile) as the other (plus one), and
#: they are pockets rather than rods: the other phase's 90th-percentile distance to its edge
#: over the pockets' half-width, times the pockets' median elongation, is under ``POCKET_SPREAD``
#: (isolated rods are elongated and lie in wide background), and that elongation is under
#: ``POCKET_MAX_ELONGATION`` (a rod alone is at least 5 D long; pockets are stubby polygons).
POCKET_RATIO = 3.5
MIN_POCKET_PX = 9
POCKET_SPREAD = 14.0
POCKET_MAX_ELONGATION = 4.0
#: The pockets are sought in tiles this wide (wider than the blocks, so that fewer pockets are
#: cut by a tile's edge), at most this many of them (as many pixels as the blocks).
POCKET_TILE_PX = 128
MAX_POCKET_TILES = 22
#: Where the rods cover much of the photo, its most common level may be theirs: there (both
#: phases at Otsu's level, smoothed over a pixel, at least ``BAND_PHASE_FRACTION`` of the window
#: with the most edges, ``POLARITY_WINDOW_PX`` wide) the straight bands judge first. The rods'
#: phase shows many bands of one width (single rods and bundles), the other phase (gaps and
#: pockets between rods) few: the polarity whose bands
#: (:func:`rodvision.detection.silhouette.band_diameter_px`) outnumber the other's
#: ``BAND_POLARITY_RATIO`` times, and number ``BAND_POLARITY_MIN`` at least, is taken, unless
#: they are under ``BAND_POLARITY_WIDTH`` of the other's width or ``BAND_POLARITY_MIN_PX`` wide
#: (the rods' bright lines, turned over, are thin dark bands; rods are 3 px wide at least), or
#: the other polarity shows no band at all (the band finder does not see this look's rods; a
#: rod's pale middle between dark rims, turned over, is a band; docs/decisions.md).
BAND_PHASE_FRACTION = 0.25
BAND_POLARITY_RATIO = 2.0
BAND_POLARITY_MIN = 20
BAND_POLARITY_WIDTH = 0.7
BAND_POLARITY_MIN_PX = 2.0
POLARITY_WINDOW_PX = 384
#: The cross-section is sampled out to this many diameters from each axis, in steps of
#: ``PROFILE_STEP_D``, over the middle ``PROFILE_ALONG`` of each line's length.
PROFILE_REACH_D = 1.0
PROFILE_STEP_D = 0.025
PROFILE_ALONG = 0.5
#: A rod's edge lies this far from its axis (diameters; blur moves the steepest climb a little).
EDGE_AT_D = (0.3, 0.75)
#: At most this many lines are sampled (the longest): plenty for a median profile.
MAX_PROFILE_LINES = 400
#: Fewer lines than this, or a body and line within ``ROD_NOISE_UNITS`` pixel-noise units of
#: the background: no look is learned (a median over fewer is a few rods', or the noise's).
MIN_PROFILE_LINES = 20
ROD_NOISE_UNITS = 3.0
#: A bright line shows where its peak above the body is at least ``LINE_NOISE_UNITS`` pixel
#: noise units (the detector averages along the rods, so a line at the noise shows) and
#: ``LINE_CONTRAST`` of the body's depth below the background (fainter, the ridge filter
#: follows noise along it), on at least ``LINE_AXES_FRACTION`` as many lines as there are dark
#: bodies (beside silhouettes the ridge filter finds a few slits between rods, no lines), and
#: its peak level at least ``rodvision.detection.levels.SLIT_MARGIN`` from the background's (a
#: slit of background between two rods is as bright as the background) or the photo beyond
#: its rims out to the rod's edge over half way back to the background (a slit has rods there).
LINE_NOISE_UNITS = 1.0
LINE_CONTRAST = 0.1
LINE_AXES_FRACTION = 0.3
#: Without a line, a body passing at most this fraction of the background is opaque.
SILHOUETTE_BODY = 0.35
#: Illumination is divided out over blocks this many diameters wide.
BACKGROUND_BLOCK_D = 8.0
#: The sample window: the darkest square this many pixels wide, or this many diameters.
WINDOW_PX = 512
WINDOW_D = 64.0


@dataclass(frozen=True)
class Look:
    """A rod's look in one photo (levels are fractions of the background, after the
    illumination is divided out and, for front-lit photos, the photo turned over).

    Attributes
    ----------
    kind : str
        "line", "body" or "silhouette".
    front_lit : bool
        Rods lighter than the background: the detector works on the photo turned over.
    line_shows : bool
        A bright axial line shows (``kind`` "line").
    line_fwhm_px : float
        Its full width at half maximum, pixels (NaN without a line).
    line_peak : float
        Its peak above the body level.
    body_level : float
        The rod's darkest level across it (its rims).
    background_level : float
        The background beyond the rods' edges (near 1; lower where the bright lines, brighter
        than the background, set the illumination's estimate).
    edge_width_px : float
        The climb from the rim back to the background at the rod's edge, 10 % to 90 % (pixels).
    background : float
        The background level, in the photo's own units.
    noise : float
        Pixel noise, a fraction of the background.
    diameter_px : float
        The rod diameter the cross-section was sampled at.
    n_lines : int
        Rods whose cross-section went into the profile.
    n_line_axes, n_body_axes : int
        Of the bright lines and of the dark bodies' axes sampled, how many had a rod's
        cross-section (:func:`cross_section`; 0 where no look was learned): where the lines'
        are as many, every rod shows its line.
    """

    kind: str
    front_lit: bool
    line_shows: bool
    line_fwhm_px: float
    line_peak: float
    body_level: float
    background_level: float
    edge_width_px: float
    background: float
    noise: float
    diameter_px: float
    n_lines: int
    n_line_axes: int = 0
    n_body_axes: int = 0

    def to_dict(self):
        """The look as a JSON-able dict (NaN as None)."""
        return {key: (None if isinstance(value, float) and not np.isfinite(value) else value)
                for key, value in asdict(self).items()}

    @property
    def line_level(self):
        """The line's peak level (fraction of the background)."""
        return self.body_level + (self.line_peak if self.line_shows else 0.0)


def fixed_look(diameter_px=float("nan"), front_lit=False):
    """The look assumed where none is learned (too few rods, or too little contrast): the fixed
    levels of :mod:`rodvision.detection.levels` (rims at twice ``MIN_LINE_LEVEL``, a line dimmer
    than the background); as nothing is known of it, kind "body", so that the rods are looked for
    on their dark bodies and as silhouettes too, not on their bright lines alone."""
    nan = float("nan")
    return Look(kind="body", front_lit=bool(front_lit), line_shows=True, line_fwhm_px=nan,
                line_peak=0.0, body_level=2.0 * MIN_LINE_LEVEL, background_level=1.0 + SLIT_MARGIN, edge_width_px=nan,
                background=nan, noise=nan, diameter_px=float(diameter_px), n_lines=0)


def check_look(look):
    """Raise unless ``look`` is "auto" or one of ``KINDS``."""
    if look != AUTO and look not in KINDS:
        raise InputError(f"look: must be one of auto, {', '.join(KINDS)}; got {look!r}")


def is_front_lit(image, mask=None):
    """Whether the rods are lighter than the background.

    Where the rods cover much of the photo, from the straight bands of either polarity where one
    outnumbers the other (see ``BAND_PHASE_FRACTION``, :func:`_band_polarity`). Else, where the
    rods lie densely, from the pockets of background between them (see ``POCKET_RATIO``,
    :func:`_pocket_polarity`). Else (see ``FRONT_DARK_FRACTION``) per block of
    ``POLARITY_BLOCK_PX`` (at most ``MAX_POLARITY_BLOCKS`` of them, spread over the photo or the
    mask, :func:`_polarity_blocks`): the most common level of the photo smoothed over a pixel,
    and the fractions of pixels darker and lighter than it by a few noise units.
    """
    image = np.asarray(image, dtype=np.float32)
    block = int(min(POLARITY_BLOCK_PX, *image.shape))
    corners = _polarity_blocks(image.shape, mask, block)
    if len(corners) == 0:
        return False
    bands = _band_polarity(image, mask)
    if bands is not None:
        return bands
    pockets = _pocket_polarity(image, mask)
    if pockets is not None:
        return pockets
    # The level and the noise over the whole photo, mask or not (blocks stacked as rows of
    # pixels: the noise from differences along rows within blocks).
    raw = np.stack([image[top:top + block, left:left + block] for top, left in _polarity_blocks(image.shape, None, block)])
    level = float(np.median(raw)) or 1.0
    step = max(POLARITY_NOISE_UNITS * ridges.noise_sigma(raw.reshape(-1, block) / level) / (2.0 * np.sqrt(np.pi)),
               POLARITY_MIN_STEP)
    # Each block's smoothed levels in order: its median, percentiles, histogram and the pixels
    # darker or lighter than a level all follow from them.
    blocks = np.sort(np.stack([_smoothed_block(image, top, left, block) for top, left in corners]).reshape(len(corners), -1),
                     axis=1)
    values = blocks / np.maximum(np.median(blocks, axis=1), 1e-6)[:, None]
    low, high = np.percentile(values, [0.5, 99.5], axis=1)
    counts, edges = _sorted_row_histograms(values, low, np.maximum(high, low + 1e-6), 64)
    rows, peak = np.arange(len(values)), np.argmax(counts, axis=1)
    mode = 0.5 * (edges[rows, peak] + edges[rows, peak + 1])
    darker = np.array([np.searchsorted(row, level - step) for row, level in zip(values, mode)]) / values.shape[1]
    lighter = 1.0 - np.array([np.searchsorted(row, level + step, side="right") for row, level in zip(values, mode)]) / values.shape[1]
    depth = mode - low
    return bool(np.median(darker) < FRONT_DARK_FRACTION and darker.mean() < FRONT_RATIO * lighter.mean()
                and np.median(depth) < FRONT_DEPTH_NOISE / POLARITY_NOISE_UNITS * step)


def _band_polarity(image, mask):
    """Whether the rods are lighter than the background, from how many straight bands of one
    width each polarity shows (see ``BAND_PHASE_FRACTION``), or None where one phase fills the
    window or neither polarity's bands outnumber the other's."""
    edges = cv2.magnitude(cv2.Sobel(image, cv2.CV_32F, 1, 0), cv2.Sobel(image, cv2.CV_32F, 0, 1))
    if mask is not None:
        edges[~mask] = 0.0
    # the window least "dark" in minus the edge strength: the one with the most edges
    window, window_mask = busiest_window(image, mask, POLARITY_WINDOW_PX, cv2.integral(-edges, sdepth=cv2.CV_64F))
    smoothed = cv2.GaussianBlur(window, (0, 0), 1.0)
    split = _otsu_grey(smoothed if window_mask is None else smoothed[window_mask])
    if split is None:
        return None
    grey, level = split
    dark_fraction = float(np.mean(grey <= level))
    if min(dark_fraction, 1.0 - dark_fraction) < BAND_PHASE_FRACTION:
        return None  # one phase fills the window: its level is the background's, as the blocks judge
    found = []  # (bands counted, their width) with the photo as it is, then turned over
    for front_lit in (False, True):
        try:
            # the bands as they show: joining the rims of each rod serves measuring D, not counting bands
            width_px, _, count = band_diameter_px(working_image(window, front_lit), window_mask, join_rims=False)
            found.append((count, width_px))
        except InputError:
            found.append((0, 0.0))
    for front_lit, ((count, width_px), (other_count, other_px)) in ((True, found[::-1]), (False, found)):
        if (other_count > 0 and count >= max(BAND_POLARITY_MIN, BAND_POLARITY_RATIO * other_count)
                and width_px >= max(BAND_POLARITY_MIN_PX, BAND_POLARITY_WIDTH * other_px)):
            return front_lit
    return None


def _pocket_polarity(image, mask):
    """Whether the background is the darker phase, judged from the pockets (see ``POCKET_RATIO``)
    in tiles of ``POCKET_TILE_PX`` (at most ``MAX_POCKET_TILES``) of ``image`` smoothed over a
    pixel, or None when the pockets do not tell."""
    block = int(min(POCKET_TILE_PX, *image.shape))
    corners = _polarity_blocks(image.shape, mask, block, MAX_POCKET_TILES)
    if len(corners) == 0:
        return None
    smoothed = np.stack([_smoothed_block(image, top, left, block) for top, left in corners])
    n = len(smoothed)
    split = _otsu_grey(smoothed)
    if split is None:
        return None
    grey, level = split
    # The tiles stacked with a row between each that belongs to neither phase.
    bright = np.zeros((n, block + 1, block), np.uint8)
    bright[:, :block] = grey > level
    dark = np.zeros_like(bright)
    dark[:, :block] = grey <= level
    bright, dark = bright.reshape(-1, block), dark.reshape(-1, block)
    found = {name: _pockets(phase, block) for name, phase in (("bright", bright), ("dark", dark))}
    (n_bright, _, _), (n_dark, _, _) = found["bright"], found["dark"]
    if n_dark >= POCKET_RATIO * (n_bright + 1):
        name, other = "dark", bright
    elif n_bright >= POCKET_RATIO * (n_dark + 1):
        name, other = "bright", dark
    else:
        return None
    _, half_width, elongation = found[name]
    distance = cv2.distanceTransform(other, cv2.DIST_L2, 3)
    spread = np.percentile(distance[other > 0], 90) / half_width * elongation if other.any() else np.inf
    return name == "dark" if spread < POCKET_SPREAD and elongation < POCKET_MAX_ELONGATION else None


def _otsu_grey(values):
    """``values`` scaled to 0-255 (uint8, same shape) over their range, and Otsu's level of
    them; None where they are all equal."""
    low, high = float(values.min()), float(values.max())
    if high <= low:
        return None
    grey = np.round(255.0 * (values - low) / (high - low)).astype(np.uint8)
    level, _ = cv2.threshold(grey.reshape(1, -1), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return grey, level


def _pockets(phase, block):
    """The pockets of ``phase`` (uint8 0/1, tiles ``block`` wide stacked with a row between):
    its pieces of ``MIN_POCKET_PX`` pixels or more touching no tile's edge. Their number, median
    half-width (pixels, from the second moments) and median elongation (length over width)."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(phase, connectivity=4)
    left, top, width, height, area = stats[:, 0], stats[:, 1], stats[:, 2], stats[:, 3], stats[:, 4]
    row = top % (block + 1)
    keep = (area >= MIN_POCKET_PX) & (left > 0) & (left + width < block) & (row > 0) & (row + height < block)
    keep[0] = False
    if not keep.any():
        return 0, np.nan, np.nan
    ys, xs = np.nonzero(keep[labels])
    label = labels[ys, xs]
    weight = area.astype(np.float64)
    moment = {key: np.bincount(label, values, count)[keep] / weight[keep]
              for key, values in (("x", xs), ("y", ys), ("xx", xs * xs), ("yy", ys * ys), ("xy", xs * ys))}
    cxx = moment["xx"] - moment["x"] ** 2
    cyy = moment["yy"] - moment["y"] ** 2
    cxy = moment["xy"] - moment["x"] * moment["y"]
    mean, det = 0.5 * (cxx + cyy), cxx * cyy - cxy ** 2
    minor = np.maximum(mean - np.sqrt(np.maximum(mean ** 2 - det, 0.0)), 1e-6)
    major = 2.0 * mean - minor
    # A rectangle w wide has second moment w^2 / 12 across it.
    return int(keep.sum()), float(np.median(np.sqrt(3.0 * minor))), float(np.median(np.sqrt(major / minor)))


def _polarity_blocks(shape, mask, block, limit=MAX_POLARITY_BLOCKS):
    """The top-left corners (n x 2) of the blocks ``block`` pixels wide that :func:`is_front_lit`
    judges: of the photo's grid of blocks, those at least half in ``mask``, and of those at most
    ``limit`` evenly spread in row-major order."""
    rows, cols = shape[0] // block, shape[1] // block
    if mask is None:
        inside = np.arange(rows * cols)
    else:
        cover = mask[:rows * block, :cols * block].reshape(rows, block, cols, block).mean(axis=(1, 3)).ravel()
        inside = np.flatnonzero(cover > 0.5)
    if inside.size > limit:
        inside = inside[np.linspace(0, inside.size - 1, limit).round().astype(np.intp)]
    return np.column_stack([inside // cols * block, inside % cols * block])


def _smoothed_block(image, top, left, block):
    """The block of ``image`` at (``top``, ``left``) smoothed over a pixel (Gaussian sigma 1), as
    it is in the whole photo so smoothed: blurred with a margin of the kernel's reach around it."""
    margin = SMOOTHING_REACH_PX
    y0, x0 = max(top - margin, 0), max(left - margin, 0)
    patch = image[y0:top + block + margin, x0:left + block + margin]
    smoothed = cv2.GaussianBlur(patch, (0, 0), 1.0)
    return smoothed[top - y0:top - y0 + block, left - x0:left - x0 + block]


def _sorted_row_histograms(values, low, high, bins):
    """``np.histogram(values[r], bins, range=(low[r], high[r]))`` of every row ``r`` of
    ``values``, each row sorted: the counts (rows x bins) and the edges (rows x bins + 1), as
    numpy assigns values to bins (``edges[i] <= v < edges[i + 1]``, the last bin closed)."""
    dtype = np.result_type(low, high, values)
    edges = np.linspace(low, high, bins + 1, axis=1, dtype=dtype)
    # How many of each row's values lie below each edge (at or below the last one).
    below = np.array([np.searchsorted(row.astype(dtype), row_edges) for row, row_edges in zip(values, edges)])
    below[:, -1] = [np.searchsorted(row.astype(dtype), edge, side="right") for row, edge in zip(values, edges[:, -1])]
    return np.diff(below, axis=1), edges


def working_image(image, front_lit):
    """The photo as the detector sees it: as it is, or turned over (front-lit: the brightest
    level becomes the darkest, so that the rods are darker than the background)."""
    image = np.asarray(image, dtype=np.float32)
    if not front_lit:
        return image
    return float(image.max()) * 1.02 + 1e-6 - image


def look_at_diameter(seen, mask, diameter_px, front_lit=False):
    """The look of the rods of diameter ``diameter_px`` on the working image ``seen``
    (:func:`working_image`), front-lit or not (:func:`is_front_lit`).

    Raises
    ------
    InputError
        No rods are seen (a uniform photo, or noise alone).
    """
    window, window_mask = busiest_window(seen, mask, int(max(WINDOW_PX, WINDOW_D * diameter_px)))
    normalised = ridges.normalise_illumination(window, BACKGROUND_BLOCK_D * diameter_px)
    background_pixels = window[normalised > 0.9]
    background = float(np.median(background_pixels)) if background_pixels.size else float(np.median(window))
    noise = float(ridges.noise_sigma(normalised))
    if front_lit:
        background = float(seen.max()) * 1.02 + 1e-6 - background  # in the photo's own units
    # Across the bright lines first: where a line shows, they are the rods' axes; else across
    # the axes of the dark bodies (which a bright line would pull off the axis).
    lines = rod_candidates(window, diameter_px, None, window_mask, body_look=False)
    on_lines = cross_section(normalised, lines, diameter_px)
    on_bodies = cross_section(normalised, body_axes(normalised, diameter_px, window_mask), diameter_px)
    counts = {"n_line_axes": on_lines[-1], "n_body_axes": on_bodies[-1]}
    if on_lines[-1] >= max(MIN_PROFILE_LINES, LINE_AXES_FRACTION * on_bodies[-1]):
        look = _look_from_profile(*on_lines, diameter_px, front_lit, background, noise, strict=False)
        if look is not None and look.line_shows:
            return dataclasses.replace(look, **counts)
    if on_bodies[-1] < MIN_PROFILE_LINES:
        raise InputError("image: no rods seen (no straight bright lines found)")
    return dataclasses.replace(_look_from_profile(*on_bodies, diameter_px, front_lit, background, noise), **counts)


def cross_section(normalised, axes, diameter_px):
    """The rods' mean cross-section: the median, over the lines ``axes`` that look like rods'
    axes, of the illumination-normalised photo averaged along the middle of each line and
    folded about it.

    A line is a rod's axis where its darkest rim lies within half a diameter and the photo
    climbs back at least half way to the background beyond it (on one side at least), its
    steepest climb at the rod's edge; of those, the stronger half (ridge strength) is used
    (ridges beside the rods' own, and on noise, are weaker).

    Returns
    -------
    radii_px, profile : numpy.ndarray
        Distances from the axis (pixels) and the level there (background 1).
    background : float
        The level the photo climbs back to beyond the rods' edges (the median over the lines
        used of the brighter side's top).
    n_lines : int
    """
    axes = axes.nlargest(MAX_PROFILE_LINES, "length_px")
    step_px = PROFILE_STEP_D * diameter_px
    radii_px = np.arange(0.0, PROFILE_REACH_D * diameter_px + 0.5 * step_px, step_px)
    if axes.empty:
        return radii_px, np.ones_like(radii_px), 1.0, 0
    along = np.linspace(-0.5, 0.5, 9) * PROFILE_ALONG
    theta = np.deg2rad(axes["angle_deg"].to_numpy())
    ux, uy = np.cos(theta)[:, None, None], -np.sin(theta)[:, None, None]
    s = along[None, :, None] * axes["length_px"].to_numpy()[:, None, None]
    x0, y0 = axes["x_px"].to_numpy()[:, None, None], axes["y_px"].to_numpy()[:, None, None]
    sides = []
    for sign in (-1.0, 1.0):
        r = sign * radii_px[None, None, :]
        xs, ys = x0 + s * ux - r * uy, y0 + s * uy + r * ux
        sides.append(ridges.sample_bilinear(normalised, xs, ys).mean(axis=1))
    folded = 0.5 * (sides[0] + sides[1])
    inside = radii_px <= 0.5 * diameter_px
    rim = np.where(inside[None, :], folded, np.inf).min(axis=1)
    beyond = np.maximum(sides[0], sides[1])[:, ~inside].max(axis=1)
    rim = np.minimum(rim, beyond)
    # ... and the steepest climb beyond the rim, on the freer side, lies at the rod's edge
    # (``EDGE_AT_D``; beside a slit between two rods it lies a whole rod further out).
    free = np.where((sides[0][:, ~inside].max(axis=1) >= sides[1][:, ~inside].max(axis=1))[:, None], sides[0], sides[1])
    rim_at = np.argmin(np.where(inside[None, :], free, np.inf), axis=1)
    climb = np.where(np.arange(radii_px.size - 1)[None, :] >= rim_at[:, None], np.diff(free, axis=1), -np.inf)
    edge_px = radii_px[np.argmax(climb, axis=1)] + 0.5 * step_px
    rod = ((beyond - rim >= 0.5 * (np.median(beyond) - rim)) & (edge_px >= EDGE_AT_D[0] * diameter_px)
           & (edge_px <= EDGE_AT_D[1] * diameter_px))
    if not rod.any():
        return radii_px, np.ones_like(radii_px), 1.0, 0
    strength = axes["strength"].to_numpy()[rod]
    strong = strength >= np.median(strength)
    return radii_px, np.median(folded[rod][strong], axis=0), float(np.median(beyond[rod][strong])), int(strong.sum())


def _look_from_profile(radii_px, profile, level, n_lines, diameter_px, front_lit, background, noise, strict=True):
    """The :class:`Look` of a folded cross-section (see :func:`cross_section`); where it shows
    no rod, an InputError (``strict``) or None."""
    inside = radii_px <= 0.5 * diameter_px
    rim_at = int(np.argmin(np.where(inside, profile, np.inf)))
    body = float(profile[rim_at])
    centre = float(profile[0])
    if level - body < ROD_NOISE_UNITS * noise and centre - level < ROD_NOISE_UNITS * noise:
        if not strict:
            return None
        raise InputError("image: no rods seen (no straight bright lines found)")
    peak = centre - body
    # A line as bright as the background is a rod's (not a slit of background between two rods)
    # where the photo beyond the rims, out to the rod's edge, climbs over half way back to the
    # background: a slit has the neighbours' dark bodies there.
    beyond = (radii_px >= 0.5 * diameter_px) & (radii_px <= EDGE_AT_D[1] * diameter_px)
    clear_beside = bool(np.median(profile[beyond]) >= 0.5 * (body + level))
    line_shows = (peak >= max(LINE_NOISE_UNITS * noise, LINE_CONTRAST * (level - body)) and rim_at > 0
                  and (abs(centre - level) >= SLIT_MARGIN or clear_beside))
    fwhm_px = np.nan
    if line_shows:
        half = body + 0.5 * peak
        below = np.flatnonzero(profile[:rim_at + 1] < half)
        k = int(below[0]) if below.size else rim_at
        # Linear interpolation of the half-level crossing between k - 1 and k.
        r0, r1, p0, p1 = radii_px[k - 1], radii_px[k], profile[k - 1], profile[k]
        fwhm_px = float(2.0 * (r0 + (p0 - half) / (p0 - p1) * (r1 - r0))) if p0 != p1 else float(2.0 * r1)
    outside = profile[rim_at:]
    top = body + np.array([0.1, 0.9]) * (max(float(outside.max()), body + 1e-6) - body)  # the rim's climb
    at = [rim_at + int(np.argmax(outside >= level)) for level in top]
    edge_width_px = float(radii_px[at[1]] - radii_px[at[0]])
    if line_shows:
        kind = "line"
    else:
        kind = "silhouette" if body <= SILHOUETTE_BODY else "body"
    return Look(kind=kind, front_lit=bool(front_lit), line_shows=bool(line_shows), line_fwhm_px=fwhm_px,
                line_peak=float(peak), body_level=body, background_level=float(level), edge_width_px=edge_width_px, background=background,
                noise=noise, diameter_px=float(diameter_px), n_lines=int(n_lines))
