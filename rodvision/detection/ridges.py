"""The bright axial line of each rod as a ridge: illumination removal and a Hessian ridge filter.

A backlit rod shows dark rims and a bright line along its axis (the middle third of its width).
This module turns a photo into *ridge points*: pixels on the centre of a bright line, each with a
sub-pixel position across the line (Steger's method: the zero of the first derivative along the
line's normal), the line's direction, and its strength (minus the Hessian's most negative
eigenvalue). Thresholds work on ridge strength relative to the image noise, never on intensity,
so an illumination gradient does not break lines apart.
"""

from dataclasses import dataclass

import cv2
import numpy as np

from rodsim.jit import inner_kernel, kernel


#: Standard deviation of the Gaussian of the ridge filter, in rod diameters.
RIDGE_SIGMA_D = 0.1
#: Smallest Gaussian the filter uses, in pixels of the photo (a narrower one follows the pixel
#: staircase of a thin line instead of the line).
MIN_SIGMA_PX = 0.5


#: Offset stored where the image is not curved like a ridge (no centre nearby).
_NO_CENTRE_PX = 10.0


#: Distance from a line, in diameters, at which its dark rims are looked for.
FLANK_D = 0.25
#: Smallest distance (photo pixels) from a line at which its rims are looked for.
MIN_FLANK_PX = 1.0
#: Half-length (diameters) of the average along the rods' direction (see smooth_along_lines).
ALONG_SMOOTHING_D = 0.75
#: Rods thinner than this (pixels), and than ``NATIVE_FROM_PX``, are looked for on a copy of the
#: photo upsampled so that the filter sees them at least this wide.
MIN_FILTER_DIAMETER_PX = 8.0
#: Below ``MIN_FILTER_DIAMETER_PX``, :func:`filter_zoom` interpolates log-linearly between these
#: zooms at these rod diameters (pixels of the photo); below the first, the filter sees the rods
#: ``MIN_FILTER_DIAMETER_PX`` wide: the integer zoom ceil(8 / D) where photos of 3 and 5 px/D
#: calibrate and are given, interpolated between (docs/decisions.md).
ZOOM_KNOTS_PX = (8.0 / 3.0, 4.0, 4.9, 5.5, MIN_FILTER_DIAMETER_PX)
ZOOM_KNOTS = (3.0, 3.0, 2.0, 2.0, 1.0)
#: Rods at least this wide (pixels) are looked for on the photo as it is (zoom 1, one look), not
#: upsampled the 1.0-1.013 times that ``MIN_FILTER_DIAMETER_PX`` asks for: as good, at a fifth
#: of the CPU (docs/decisions.md).
NATIVE_FROM_PX = 7.9


def upsample_for_filter(image, diameter_px, mask=None):
    """Upsample (bilinear: no overshoot at sharp edges, which would look like lines) a photo of thin rods so that each is at least ``MIN_FILTER_DIAMETER_PX`` wide.

    The ridge filter's finite differences then resolve a line about one pixel wide at any angle.
    The factor need not be an integer (:func:`filter_zoom`): a point ``x`` of the photo lies at
    ``zoom * x + (zoom - 1) / 2`` on the upsampled grid, along both axes.

    Returns
    -------
    image, mask, zoom
        The upsampled image and mask (unchanged when ``zoom`` is 1) and the factor.
    """
    zoom = filter_zoom(diameter_px)
    if zoom <= 1:
        return image, mask, 1
    height, width = image.shape
    shape = (int(round(width * zoom)), int(round(height * zoom)))
    offset = 0.5 * (zoom - 1.0)
    to_big = np.float64([[zoom, 0.0, offset], [0.0, zoom, offset]])
    big = cv2.warpAffine(np.asarray(image, dtype=np.float32), to_big, shape, flags=cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_REPLICATE)
    if mask is not None:
        mask = cv2.warpAffine(mask.astype(np.uint8), to_big, shape, flags=cv2.INTER_NEAREST,
                              borderMode=cv2.BORDER_REPLICATE) > 0
    return big, mask, zoom


def filter_zoom(diameter_px):
    """How many times :func:`upsample_for_filter` upsamples a photo of rods ``diameter_px`` wide
    (1: not at all), continuous in the diameter (see ``ZOOM_KNOTS``) below ``NATIVE_FROM_PX``,
    1 from it; below it never so little that the filter sees the rods less than
    ``MIN_FILTER_DIAMETER_PX`` wide."""
    if diameter_px >= NATIVE_FROM_PX:
        return 1.0
    knots = np.interp(np.log(diameter_px), np.log(ZOOM_KNOTS_PX), np.log(ZOOM_KNOTS))
    return float(max(MIN_FILTER_DIAMETER_PX / diameter_px, np.exp(knots)))


def flank_px(diameter_px, zoom=1):
    """Where a rod's dark rim is looked for, beside its line (pixels of a grid upsampled ``zoom``
    times): ``FLANK_D`` diameters (inside the dark rim, which spans about D/5 to D/2, where
    blur does not yet bring in the background beyond the rod's edge), but at least
    ``MIN_FLANK_PX`` photo pixels so that on thin rods a line straddling two pixel rows is not
    taken for its own rim."""
    return max(FLANK_D * diameter_px, MIN_FLANK_PX * zoom)


def smooth_along_lines(image, diameter_px):
    """Average the photo along the local direction of the rods, over +-``ALONG_SMOOTHING_D`` D.

    The direction comes from the structure tensor of the photo (gradients smoothed over half a
    diameter: the rods' dark edges set it). Averaging along a rod keeps its profile across and
    lowers the noise, so that a weak bright line a few pixels wide stands out; where rods meet at
    an angle the direction is uncertain and the average mixes them a little.
    """
    image = np.asarray(image, dtype=np.float32)
    gx = cv2.Sobel(image, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
    gy = cv2.Sobel(image, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
    rho = max(0.5 * diameter_px, 1.0)
    jxx = cv2.GaussianBlur(gx * gx, (0, 0), rho)
    jxy = cv2.GaussianBlur(gx * gy, (0, 0), rho)
    jyy = cv2.GaussianBlur(gy * gy, (0, 0), rho)
    # The rods run across the dominant gradient direction.
    theta = 0.5 * np.arctan2(2.0 * jxy, jxx - jyy) + 0.5 * np.pi
    reach = max(int(round(ALONG_SMOOTHING_D * diameter_px)), 1)
    return _average_along(image, np.cos(theta).astype(np.float32), np.sin(theta).astype(np.float32), reach)


def body_darkness(image, diameter_px, ring_d=1.0):
    """How much darker the photo is over a disc one diameter wide around each pixel than over
    the ring around that disc, out to ``ring_d`` diameters from the pixel.

    The mean of the ring minus that of the disc (the background being 1): a matched filter for
    the whole dark body of a rod, whatever its bright line does. On a rod's axis the disc holds
    the rod and the ring mostly background (or the neighbour that touches it on one side);
    between two rods touching side by side the ring holds both rods, so each rod's axis, not
    the gap between them, becomes a bright ridge.
    """
    radius_px = 0.5 * diameter_px
    outer_px = ring_d * diameter_px
    reach = int(np.ceil(outer_px))
    y, x = np.mgrid[-reach:reach + 1, -reach:reach + 1]
    distance_sq = x * x + y * y
    disc = (distance_sq <= radius_px**2).astype(np.float32)
    ring = ((distance_sq > radius_px**2) & (distance_sq <= outer_px**2)).astype(np.float32)
    kernel = ring / ring.sum() - disc / disc.sum()
    return cv2.filter2D(np.asarray(image, dtype=np.float32), -1, kernel, borderType=cv2.BORDER_REFLECT)


@kernel(fastmath={"reassoc", "contract", "nsz", "arcp"})
def _average_along(image, tx, ty, reach):
    """Mean of bilinear samples at p + k t, k = -reach..reach, for every pixel p.

    The sum may be reordered (fastmath: vectorised, twice as fast); it runs in float64, so the
    float32 means are those of the sum in order, but for a rare last bit.
    """
    rows, cols = image.shape
    out = np.empty(image.shape, np.float32)  # not np.empty_like: one function less to compile
    for r in range(rows):
        for c in range(cols):
            total = 0.0
            for k in range(-reach, reach + 1):
                x = min(max(c + k * tx[r, c], 0.0), cols - 1.001)
                y = min(max(r + k * ty[r, c], 0.0), rows - 1.001)
                x0, y0 = int(x), int(y)
                fx, fy = x - x0, y - y0
                total += ((1 - fx) * (1 - fy) * image[y0, x0] + fx * (1 - fy) * image[y0, x0 + 1]
                          + (1 - fx) * fy * image[y0 + 1, x0] + fx * fy * image[y0 + 1, x0 + 1])
            out[r, c] = total / (2 * reach + 1)
    return out


def ridge_sigma_px(diameter_px, zoom=1):
    """Scale of the ridge filter (pixels) for rods of diameter ``diameter_px``, both on a grid
    upsampled ``zoom`` times from the photo."""
    return max(RIDGE_SIGMA_D * diameter_px, MIN_SIGMA_PX * zoom)


def normalise_illumination(image, scale_px):
    """Divide the photo by a smooth estimate of its bright background.

    The background is the 90th percentile of blocks about ``scale_px`` wide (so that rods, which
    are darker than the background, barely move it), or that of the brightest neighbouring block
    where a block is much darker than it, interpolated smoothly over the image.

    Parameters
    ----------
    image : numpy.ndarray
        2-D float photo, background bright.
    scale_px : float
        Block size; several rod diameters, so that every block holds some background or line.

    Returns
    -------
    numpy.ndarray
        float32 image, about 1 on the background.
    """
    image = np.asarray(image, dtype=np.float32)
    height, width = image.shape
    block = int(min(max(8, round(scale_px)), height, width))
    n_y, n_x = max(1, height // block), max(1, width // block)
    # Every other row and column of each block is plenty for its percentile.
    blocks = image[: n_y * block, : n_x * block].reshape(n_y, block, n_x, block)[:, ::2, :, ::2]
    level = np.percentile(blocks.transpose(0, 2, 1, 3).reshape(n_y, n_x, -1), 90, axis=2)
    # A block much darker than its brightest neighbour holds no background (a wall, a dense
    # patch of pile): it takes that neighbour's level instead.
    level = level.astype(np.float32)
    brightest = cv2.dilate(level, np.ones((3, 3), np.uint8))
    level = np.where(level < DARK_BLOCK_FRACTION * brightest, brightest, level)
    floor = max(float(np.median(level)) * 0.05, 1e-6)
    level = np.maximum(level, floor)
    level = cv2.GaussianBlur(level, (0, 0), 0.5) if min(n_y, n_x) > 1 else level
    # Block centres sit at (k + 1/2) * block; resize maps the grid's edges onto the image's.
    background = cv2.resize(level, (width, height), interpolation=cv2.INTER_LINEAR)
    return image / background


#: A background block darker than this fraction of its brightest neighbour holds no background.
DARK_BLOCK_FRACTION = 0.8
#: Smallest pixel noise assumed, as a fraction of the background (8-bit quantisation, and
#: so that thresholds never fall to zero on a noise-free image).
MIN_NOISE = 0.005
#: The noise is measured on every this many rows (plenty of pixels, a quarter of the work).
NOISE_ROW_STEP = 4


def noise_sigma(image):
    """Robust estimate of the pixel noise of an image (MAD of neighbour differences), at least
    ``MIN_NOISE``."""
    diff = np.diff(np.asarray(image, dtype=np.float32)[::NOISE_ROW_STEP], axis=1).ravel()
    mad = float(median_reordering(np.abs(diff - median_reordering(diff))))
    return max(1.4826 * mad / np.sqrt(2.0), MIN_NOISE)


def median_reordering(values):
    """``np.median`` of a 1-D float array without NaN (the same value and dtype, up to the sign
    of a zero), found by one partition of the array in place (its order is lost): the middle
    value, or the mean of the two middle ones."""
    half = values.size // 2
    if values.size % 2:
        values.partition(half)
        return values[half]
    values.partition(half - 1)
    return (values[half - 1] + values[half:].min()) / 2


@dataclass(frozen=True)
class RidgeField:
    """The ridge filter's output over an image.

    Attributes
    ----------
    strength : numpy.ndarray
        Minus the most negative Hessian eigenvalue where positive (bright ridges), else 0.
    normal_x, normal_y : numpy.ndarray
        Unit normal across the line at each pixel (pixel axes, y down).
    offset_px : numpy.ndarray
        Signed sub-pixel offset of the line centre from the pixel centre along the normal
        (a large value where the image does not curve like a ridge).
    smoothed : numpy.ndarray
        The image smoothed at the filter's scale.
    sigma_px : float
        The filter's scale.
    """

    strength: np.ndarray
    normal_x: np.ndarray
    normal_y: np.ndarray
    offset_px: np.ndarray
    smoothed: np.ndarray
    sigma_px: float


def smooth(image, sigma_px):
    """The image smoothed by a Gaussian of standard deviation ``sigma_px`` (float32)."""
    return cv2.GaussianBlur(np.asarray(image, dtype=np.float32), (0, 0), sigma_px)


def ridge_field(image, sigma_px):
    """Hessian ridge filter at scale ``sigma_px`` (see :class:`RidgeField`)."""
    smoothed = smooth(image, sigma_px)
    strength, nx, ny, offset = _hessian_ridges(smoothed)
    return RidgeField(strength, nx, ny, offset, smoothed, float(sigma_px))


@kernel
def _hessian_ridges(smoothed):
    """Per pixel, from central differences of the smoothed image (the edge pixels repeated
    beyond the border): ridge strength (minus the most negative Hessian eigenvalue, where
    negative), its eigenvector (the line's normal) and the sub-pixel offset of the line's centre
    along it (the zero of the first derivative); see :func:`_ridge_at`."""
    rows, cols = smoothed.shape
    strength = np.empty((rows, cols), np.float32)
    normal_x = np.empty((rows, cols), np.float32)
    normal_y = np.empty((rows, cols), np.float32)
    offset = np.empty((rows, cols), np.float32)
    for r in range(rows):
        above, row, below = smoothed[max(r - 1, 0)], smoothed[r], smoothed[min(r + 1, rows - 1)]
        # The first and last columns (clamped neighbours), then the inner ones: a loop without
        # clamping runs more than twice as fast.
        for c in range(0, cols, max(cols - 1, 1)):
            strength[r, c], normal_x[r, c], normal_y[r, c], offset[r, c] = _ridge_at(
                above, row, below, max(c - 1, 0), c, min(c + 1, cols - 1))
        for c in range(1, cols - 1):
            strength[r, c], normal_x[r, c], normal_y[r, c], offset[r, c] = _ridge_at(above, row, below, c - 1, c, c + 1)
    return strength, normal_x, normal_y, offset


@inner_kernel
def _ridge_at(above, row, below, left, c, right):
    """:func:`_hessian_ridges` at column ``c`` of ``row`` (neighbour columns ``left`` and
    ``right``, neighbour rows ``above`` and ``below``): strength, normal x and y, and offset;
    0, (1, 0) and ``_NO_CENTRE_PX`` where the image does not curve like a bright ridge."""
    centre = row[c]
    gx = 0.5 * (row[right] - row[left])
    gy = 0.5 * (below[c] - above[c])
    hxx = row[right] - 2.0 * centre + row[left]
    hyy = below[c] - 2.0 * centre + above[c]
    hxy = 0.25 * (below[right] - below[left] - above[right] + above[left])
    lam = 0.5 * (hxx + hyy) - np.sqrt(0.25 * (hxx - hyy) ** 2 + hxy * hxy)
    # Eigenvector of lam: (hxy, lam - hxx) or (lam - hyy, hxy), the better conditioned.
    ax, ay = hxy, lam - hxx
    bx, by = lam - hyy, hxy
    if bx * bx + by * by > ax * ax + ay * ay:
        ax, ay = bx, by
    norm = np.sqrt(ax * ax + ay * ay)
    if lam >= 0.0 or norm < 1e-12:
        return np.float32(0.0), np.float32(1.0), np.float32(0.0), np.float32(_NO_CENTRE_PX)
    ax, ay = ax / norm, ay / norm
    return np.float32(-lam), np.float32(ax), np.float32(ay), np.float32((gx * ax + gy * ay) / lam * -1.0)


def sample_bilinear(image, x_px, y_px):
    """Bilinear samples of a float32 image at pixel positions (arrays of one shape); beyond the
    border the nearest edge pixel is used."""
    x_px = np.asarray(x_px, dtype=np.float32)
    n = x_px.size
    if n == 0:
        return np.zeros(x_px.shape, np.float32)
    map_x, map_y = _sample_maps(n)
    map_x[:n] = x_px.ravel()
    map_y[:n] = np.asarray(y_px, dtype=np.float32).ravel()
    return _remap(image, map_x, map_y)[:n].reshape(x_px.shape)


#: Width of the 2-D maps that :func:`_remap` hands to ``cv2.remap`` (which bounds it).
_MAP_WIDTH = 4096


def _sample_maps(n):
    """Flat float32 maps for ``n`` (at least 1) sample positions of :func:`_remap`, the first
    ``n`` entries for the caller to fill, the rest (up to a whole row of the map) zero."""
    size = -(-n // _MAP_WIDTH) * _MAP_WIDTH if n > _MAP_WIDTH else n
    map_x, map_y = np.empty(size, np.float32), np.empty(size, np.float32)
    map_x[n:], map_y[n:] = 0.0, 0.0
    return map_x, map_y


def _remap(image, map_x, map_y):
    """Bilinear samples (flat, float32) of ``image`` at the positions of the maps of
    :func:`_sample_maps`; beyond the border the nearest edge pixel is used."""
    width = min(map_x.size, _MAP_WIDTH)
    out = cv2.remap(np.asarray(image, dtype=np.float32), map_x.reshape(-1, width), map_y.reshape(-1, width),
                    cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return out.ravel()


def _flank_drop(smoothed, x_px, y_px, nx, ny, flank_px, inside=None, one_rim_px=0.0):
    """How much darker ``smoothed`` is ``flank_px`` either side of the points ``x_px``, ``y_px``,
    along their normals ``nx``, ``ny``, than at the points: the lesser of the two sides, but the
    lower side (greater y) at the points of lines along the floor (:func:`_along_floor`; with
    ``inside`` only)."""
    n = x_px.size
    if n == 0:
        return np.zeros(0, np.float32)
    # The centres, then the flanks before (minus the step along the normal) and after, each
    # position rounded once to float32.
    map_x, map_y = _sample_maps(3 * n)
    for position, centre, step in ((map_x, x_px, flank_px * nx), (map_y, y_px, flank_px * ny)):
        position[:n] = centre
        np.subtract(centre, step, out=position[n:2 * n], casting="unsafe")
        np.add(centre, step, out=position[2 * n:3 * n], casting="unsafe")
    centre, before, after = _remap(smoothed, map_x, map_y)[:3 * n].reshape(3, n)
    rim = np.maximum(before, after)
    if inside is not None:
        lower = np.where(ny > 0, after, before)
        inside_at = _remap(inside, map_x, map_y)[:3 * n].reshape(3, n)
        rim = np.where(_along_floor(inside_at, nx, ny, flank_px, one_rim_px), lower, rim)
    return centre - rim


def _along_floor(inside_at, nx, ny, flank_px, one_rim_px):
    """Which points lie on lines within 45 degrees of level, closer than ``one_rim_px`` to the
    region's outside, with their lower flank nearer it than the upper by more than
    ``flank_px``: along the floor, not along a wall. ``inside_at``: the distance from the
    outside (pixels) at the centres and flanks, as sampled by :func:`_flank_drop`."""
    inside_centre, inside_before, inside_after = inside_at
    down = ny > 0
    inside_lower, inside_upper = np.where(down, inside_after, inside_before), np.where(down, inside_before, inside_after)
    return (inside_centre < one_rim_px) & (inside_lower < inside_upper - flank_px) & (np.abs(ny) > np.abs(nx))


def noise_strength(noise, sigma_px):
    """Standard deviation of the ridge strength that white noise of ``noise`` alone gives.

    Uses the variance of a second Gaussian derivative of white noise, 3 / (16 pi sigma^6).
    """
    return noise * np.sqrt(3.0 / (16.0 * np.pi * sigma_px**6))


def noise_units(noise, sigma_px, zoom=1):
    """Standard deviations that pixel noise ``noise`` of a photo gives, on a grid upsampled
    ``zoom`` times and filtered at ``sigma_px`` (pixels of that grid).

    Returns
    -------
    strength_unit, smoothed_unit : float
        Of the ridge strength (:func:`noise_strength`) and of the smoothed image.
    """
    sigma_photo_px = sigma_px / zoom
    return noise_strength(noise, sigma_photo_px) / zoom**2, noise / (2.0 * np.sqrt(np.pi) * sigma_photo_px)


@kernel
def _centres(strength, normal_x, normal_y, offset, low, mask):
    """The pixels stronger than ``low`` (and in ``mask``, if given) whose line through their
    sub-pixel centre crosses their square, in raster order: their rows and columns, sub-pixel
    centres ``x_px``, ``y_px`` (float64 of the float32 offset along the normal), normals and
    strengths."""
    rows, cols = strength.shape
    is_centre = np.empty((rows, cols), np.bool_)  # and a fill: np.zeros compiles two functions more
    is_centre[:] = False
    n = 0
    for r in range(rows):
        for c in range(cols):
            if mask is not None and not mask[r, c]:
                continue
            if strength[r, c] > low and abs(offset[r, c]) <= 0.5 * (abs(normal_x[r, c]) + abs(normal_y[r, c])):
                is_centre[r, c] = True
                n += 1
    centre_rows, centre_cols = np.empty(n, np.int64), np.empty(n, np.int64)
    x_px, y_px = np.empty(n), np.empty(n)
    nx, ny, centre_strength = np.empty(n, np.float32), np.empty(n, np.float32), np.empty(n, np.float32)
    k = 0
    for r in range(rows):
        for c in range(cols):
            if is_centre[r, c]:
                centre_rows[k], centre_cols[k] = r, c
                nx[k], ny[k], centre_strength[k] = normal_x[r, c], normal_y[r, c], strength[r, c]
                x_px[k] = c + np.float64(offset[r, c] * nx[k])
                y_px[k] = r + np.float64(offset[r, c] * ny[k])
                k += 1
    return centre_rows, centre_cols, x_px, y_px, nx, ny, centre_strength


@kernel
def _in_groups_reaching(rows, cols, member, reaches):
    """Which points (in raster order, rows and columns ``rows``, ``cols``) are ``member`` points
    of an 8-connected group of member points any of which ``reaches``; the groups are found by
    union-find over the points, each joined to its member neighbours to the left and in the row
    above."""
    n = rows.size
    parent = np.empty(n, np.int64)
    for k in range(n):
        parent[k] = k
    above_start, above_end, row_start, p = 0, 0, 0, 0
    for k in range(n):
        if k == 0 or rows[k] != rows[k - 1]:
            above_start, above_end = (row_start, k) if k > 0 and rows[k] == rows[k - 1] + 1 else (k, k)
            row_start, p = k, above_start
        if not member[k]:
            continue
        if k > row_start and cols[k - 1] == cols[k] - 1 and member[k - 1]:
            _join(parent, k, k - 1)
        while p < above_end and cols[p] < cols[k] - 1:
            p += 1
        q = p
        while q < above_end and cols[q] <= cols[k] + 1:
            if member[q]:
                _join(parent, k, q)
            q += 1
    group_reaches = np.empty(n, np.bool_)
    group_reaches[:] = False
    for k in range(n):
        if member[k] and reaches[k]:
            group_reaches[_root(parent, k)] = True
    keep = np.empty(n, np.bool_)
    for k in range(n):
        keep[k] = member[k] and group_reaches[_root(parent, k)]
    return keep


@inner_kernel
def _root(parent, k):
    """The root of ``k``'s tree in the union-find forest ``parent`` (halving the path)."""
    while parent[k] != k:
        parent[k] = parent[parent[k]]
        k = parent[k]
    return k


@inner_kernel
def _join(parent, i, j):
    """Join the trees of ``i`` and ``j`` in the union-find forest ``parent`` (the lower root
    becomes the root)."""
    i, j = _root(parent, i), _root(parent, j)
    if i < j:  # not min and max: in an inner kernel each would compile once more
        parent[j] = i
    elif j < i:
        parent[i] = j


def ridge_points(field, low, high, flank_px, min_drop, mask=None, inside=None, one_rim_px=0.0):
    """Ridge-centre pixels kept by hysteresis on ridge strength.

    A pixel is a ridge centre when the line through its sub-pixel centre crosses the pixel's
    square (so a line leaves an unbroken 8-connected chain of centres) and the smoothed image ``flank_px`` away on both sides
    along the normal is darker than the centre by at least ``min_drop`` (a rod's line has dark
    rims on both sides; the bright side of a rod's edge has them on one side only); on lines
    along the floor closer than ``one_rim_px`` to the region's outside (``inside``: an image of
    the distance from it, pixels), the rim on the lower side suffices. Centres with strength
    above ``low`` are kept if their 8-connected group reaches ``high``.

    Returns
    -------
    dict of numpy.ndarray
        ``row``, ``col`` (pixel; in raster order), ``x_px``, ``y_px`` (sub-pixel centre),
        ``normal_x``, ``normal_y`` (unit normal across the line, pixel axes, y down; float32),
        ``strength``.
    """
    # A contiguous mask, so that _centres compiles once for masks cut out of larger images too.
    mask = None if mask is None else np.ascontiguousarray(mask)
    rows, cols, x_px, y_px, nx, ny, strength = _centres(field.strength, field.normal_x, field.normal_y,
                                                        field.offset_px, np.float32(low), mask)
    drop = _flank_drop(field.smoothed, x_px, y_px, nx, ny, flank_px, inside, one_rim_px)
    # A group is kept if its peak strength reaches ``high``: if any of its points does.
    keep = np.flatnonzero(_in_groups_reaching(rows, cols, drop >= min_drop, strength >= high))  # faster than the mask
    return {
        "row": rows[keep],
        "col": cols[keep],
        "x_px": x_px[keep],
        "y_px": y_px[keep],
        "normal_x": nx[keep],
        "normal_y": ny[keep],
        "strength": strength[keep],
    }
