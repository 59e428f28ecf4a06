"""Find the cell and the pile in a photo: side walls, floor, free surface, and the pixel map.

The cell's walls and floor show as dark bands (opaque plate edges, or the bands the renderer
draws): whole columns, or whole rows, that stay dark. Rods never do, because the light passes
through their axial line and through the gaps between them. So a band is found on a profile of
the image's 95th percentile along each column (walls) or each row (floor): the band is where
that profile falls below half way between its dark and its bright level, and its inner edge is
where the profile crosses that level (linear interpolation: sub-pixel for a blurred step). The
left wall is the left-most band in the left half, the right wall the right-most in the right
half and the floor the lowest in the bottom half; a side with no band is taken at the image edge
and reported as not found.

A turned camera tilts the walls and the floor. So each edge is also found in strips (rows for
the walls, columns for the floor) and a straight line is fitted through the strips' edge
points: the walls' slope dx/dy and the floor's slope -dy/dx are each tan(rotation). If the
cell leans, the photo is turned level by that angle and the edges are measured again there.

The free surface is the top envelope of the rods: in each column between the walls, the highest
pixel that belongs to a rod (the photo, freed of its illumination and smoothed over half a
diameter, darker than 3/4 of the background), after dropping specks narrower than half a
diameter; it is found on the photo shrunk by half a diameter, so it is good to about that.

"""

from dataclasses import dataclass

import numpy as np

from rodsim.errors import InputError
from rodsim.frame import ImageFrame
from rodvision.detection.inputs import check_size_px

BAND_QUANTILE = 95
"""Percentile of each row or column that the band profiles use (a band is dark all along)."""
PROFILE_SAMPLES = 512
"""Lines a band profile samples at most (evenly spaced), to keep large photos quick."""
MIN_BAND_CONTRAST = 0.2
"""A band must be at least this fraction darker than the bright level of its profile."""
ROD_DARKNESS = 0.75
"""A smoothed pixel darker than this fraction of the background belongs to a rod."""


STRIP_PX = 64
"""Height (walls) or width (floor) of the strips in which the edges are found again, in pixels."""
MIN_ROTATION_DEG = 0.02
"""A smaller tilt is not turned out before the edges are measured (it moves them < 0.2 px per 600 px)."""
MASK_BLOCK_ROWS = 64
"""Rows of the image whose cell coordinates :meth:`Cell.interior_mask` holds at a time."""


@dataclass(frozen=True)
class Cell:
    """The cell in a photo: its origin, width and tilt, in pixels.

    Attributes
    ----------
    origin_x_px, origin_y_px : float
        Pixel position of the floor at the left wall (origin at the centre of the top-left
        pixel, y down).
    width_px : float
        Distance between the walls, in pixels.
    rotation_deg : float
        Camera rotation: the cell appears turned counter-clockwise by this angle, as seen.
    shape_px : tuple of int
        Image (rows, columns).
    found : dict
        ``left_wall``, ``right_wall``, ``floor``: whether each was seen (else it is the image edge).
    """

    origin_x_px: float
    origin_y_px: float
    width_px: float
    rotation_deg: float
    shape_px: tuple
    found: dict

    def frame(self, px_per_d=1.0):
        """The :class:`~rodsim.frame.ImageFrame` of the cell at a scale (default: pile units of pixels)."""
        return ImageFrame(
            px_per_d=float(px_per_d), origin_x_px=self.origin_x_px, origin_y_px=self.origin_y_px, rotation_deg=self.rotation_deg
        )

    def cell_xy_px(self, rows=slice(None), cols=slice(None)):
        """Cell coordinates in pixels (x from the left wall, y up from the floor) of an image block.

        float32 arrays of the block's shape; as :meth:`ImageFrame.pixel_to_pile_xy` at 1 px per D.
        """
        row_index = np.arange(self.shape_px[0], dtype=np.float32)[rows]
        col_index = np.arange(self.shape_px[1], dtype=np.float32)[cols]
        rho = np.deg2rad(self.rotation_deg)
        cos, sin = np.float32(np.cos(rho)), np.float32(np.sin(rho))
        turned_x = col_index[None, :] - np.float32(self.origin_x_px)
        turned_y = np.float32(self.origin_y_px) - row_index[:, None]
        return turned_x * cos + turned_y * sin, turned_y * cos - turned_x * sin

    def floor_y_px(self, x_px):
        """Pixel row of the floor line at pixel columns ``x_px``."""
        return self.origin_y_px - (np.asarray(x_px, dtype=float) - self.origin_x_px) * np.tan(np.deg2rad(self.rotation_deg))

    def interior_mask(self):
        """Boolean image: pixels whose centre lies between the walls and above the floor.

        Worked out :data:`MASK_BLOCK_ROWS` rows at a time (the coordinates of a block stay in
        the cache: half the time of the whole image at once, the same mask).
        """
        mask = np.empty(self.shape_px, dtype=bool)
        for start in range(0, self.shape_px[0], MASK_BLOCK_ROWS):
            rows = slice(start, start + MASK_BLOCK_ROWS)
            x_px, y_px = self.cell_xy_px(rows)
            mask[rows] = (x_px > 0) & (x_px < self.width_px) & (y_px > 0)
        return mask

    def edges_px(self):
        """The three edges as pixel segments, each ((x0, y0), (x1, y1)): left wall, right wall, floor."""
        frame = self.frame()
        height = float(self.shape_px[0] + self.shape_px[1])  # walls run off the top of the image
        corners = {"floor_left": (0.0, 0.0), "floor_right": (self.width_px, 0.0), "top_left": (0.0, height),
                   "top_right": (self.width_px, height)}
        px = {name: tuple(float(v) for v in frame.pile_to_pixel_xy(*xy)) for name, xy in corners.items()}
        return [(px["floor_left"], px["top_left"]), (px["floor_right"], px["top_right"]), (px["floor_left"], px["floor_right"])]


@dataclass(frozen=True)
class PileRegion:
    """Where the pile is in a photo, and the map from its pixels to pile coordinates.

    Attributes
    ----------
    cell : Cell
    frame : rodsim.frame.ImageFrame
        Origin at the floor at the left wall, scale the calibrated diameter (pixels per D), y up.
    surface_y_px : numpy.ndarray
        For each image column, the pixel row of the free surface (the floor where there are no
        rods; NaN outside the walls).
    pile_mask : numpy.ndarray
        Boolean image: inside the cell and below the free surface.
    box_width_d : float
        Distance between the walls in D.
    """

    cell: Cell
    frame: ImageFrame
    surface_y_px: np.ndarray
    pile_mask: np.ndarray
    box_width_d: float

    def to_dict(self):
        """Plain values for summaries: the cell in pixels, what was found and the box width in D."""
        cell = self.cell
        return {
            "box_width_d": self.box_width_d,
            "cell_origin_x_px": cell.origin_x_px,
            "cell_origin_y_px": cell.origin_y_px,
            "cell_width_px": cell.width_px,
            "rotation_deg": cell.rotation_deg,
            **{f"{name}_found": value for name, value in cell.found.items()},
        }


def _profile(block, axis):
    """The :data:`BAND_QUANTILE` percentile of ``block`` along ``axis``, from at most
    :data:`PROFILE_SAMPLES` evenly spaced lines (a band is dark along all of them)."""
    step = max(1, block.shape[axis] // PROFILE_SAMPLES)
    sampled = block[::step] if axis == 0 else block[:, ::step]
    return _upper_percentile(sampled, BAND_QUANTILE, axis)


def _upper_percentile(values, percent, axis):
    """``numpy.percentile(values, percent, axis=axis)`` (linear interpolation), equal to it
    bit for bit and about twice as fast: one partition at the lower rank, whose neighbour
    above is the smallest value beyond it (numpy partitions at four ranks)."""
    n = values.shape[axis]
    virtual = (n - 1) * (percent / 100)
    lower = int(np.floor(virtual))
    fraction = virtual - lower
    parted = np.partition(values, lower, axis=axis)
    below = np.take(parted, lower, axis=axis)
    above = np.take(parted, range(lower + 1, n), axis=axis).min(axis=axis) if lower + 1 < n else below
    step = above - below
    # numpy's own interpolation, from whichever neighbour is nearer
    return below + step * fraction if fraction < 0.5 else above - step * (1 - fraction)


def _dark_runs(profile):
    """Runs of a profile below half way between its dark and bright levels.

    Returns a list of (first, last) index pairs (inclusive); none when the darkest value is not
    at least :data:`MIN_BAND_CONTRAST` below the bright level (the median).
    """
    bright, dark = float(np.median(profile)), float(profile.min())
    if bright <= 0 or bright - dark < MIN_BAND_CONTRAST * bright:
        return []
    below = np.concatenate([[False], profile < 0.5 * (bright + dark), [False]])
    starts = np.flatnonzero(~below[:-1] & below[1:])
    ends = np.flatnonzero(below[:-1] & ~below[1:]) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def _crossing(profile, inside, outside, threshold):
    """Sub-pixel position between neighbouring samples ``inside`` (dark) and ``outside`` (bright)."""
    dark, bright = profile[inside], profile[outside]
    fraction = (threshold - dark) / (bright - dark) if bright > dark else 0.5
    return inside + (outside - inside) * float(np.clip(fraction, 0.0, 1.0))


def _inner_edge(profile, run, step):
    """Sub-pixel inner edge of a dark run, going out of it in direction ``step`` (+1 or -1).

    The edge is where the profile crosses half way between the band's own dark level (the
    median of its far half) and the local bright level (the median of a stretch as wide as the
    band, starting half a band width beyond it), so that an illumination gradient across the
    image or noise does not move it.
    """
    first, last = run
    width = last - first + 1
    edge_sample = last if step > 0 else first
    far_half = profile[first : first + (width + 1) // 2] if step > 0 else profile[last - (width - 1) // 2 : last + 1]
    start = edge_sample + step * max(width // 2, 1)
    stop = start + step * max(width, 2)
    near_bright = profile[max(min(start, stop), 0) : max(start, stop, 0)]
    if near_bright.size == 0:
        return None
    threshold = 0.5 * (float(np.median(far_half)) + float(np.median(near_bright)))
    index = (first + last) // 2
    while 0 <= index + step < len(profile) and not profile[index] < threshold <= profile[index + step]:
        index += step
    if not 0 <= index + step < len(profile):
        return None
    return _crossing(profile, index, index + step, threshold)


def _band_edges(profile):
    """Inner edges of the first-side and last-side bands of a profile, or None for each not found.

    The first-side band is the first run in the first half (its edge is where it ends), the
    last-side band the last run in the second half (its edge is where it begins).
    """
    runs = _dark_runs(profile)
    n = len(profile)
    first_edge = last_edge = None
    if runs and runs[0][1] < n / 2 and runs[0][1] + 1 < n:
        first_edge = _inner_edge(profile, runs[0], +1)
    if runs and runs[-1][0] > n / 2 and runs[-1][0] >= 1:
        last_edge = _inner_edge(profile, runs[-1], -1)
    return first_edge, last_edge


def _strip_edges(image, axis, first, last):
    """Edge points of the bands in strips across ``image``.

    For ``axis=0`` the strips are bands of rows (from row ``first`` to ``last``) and the edges
    are the walls' (returned as lists of (row, column) for the first-side and last-side band);
    for ``axis=1`` the strips are bands of columns and the edge is the floor's (last side).
    """
    first_points, last_points = [], []
    for start in range(int(first), int(last) + 1 - STRIP_PX // 2, STRIP_PX):
        stop = min(start + STRIP_PX, int(last) + 1)
        block = image[start:stop] if axis == 0 else image[:, start:stop]
        centre = 0.5 * (start + stop - 1)
        first_edge, last_edge = _band_edges(_profile(block, axis))
        if first_edge is not None:
            first_points.append((centre, first_edge))
        if last_edge is not None:
            last_points.append((centre, last_edge))
    return first_points, last_points


def _level_cell_edges(image):
    """Edges of the cell in a (nearly) level photo, and the tilt that remains.

    Returns the left wall x, the right wall x, the floor y (pixels, from whole-image profiles),
    the ``found`` dict, and the rotation in degrees from the slopes of lines through the edges
    found in strips (their mean over the edges seen).
    """
    rows, cols = image.shape
    left, right = _band_edges(_profile(image, 0))
    found = {"left_wall": left is not None, "right_wall": right is not None}
    left = -0.5 if left is None else left
    right = cols - 0.5 if right is None else right
    between_walls = image[:, int(np.ceil(left)) : int(np.floor(right)) + 1]
    _, floor = _band_edges(_profile(between_walls, 1))
    found["floor"] = floor is not None
    floor = rows - 0.5 if floor is None else floor
    left_points, right_points = _strip_edges(image, 0, 0, floor - 1)
    _, floor_points = _strip_edges(image, 1, np.ceil(left), np.floor(right))
    # a wall x = x0 + s y and the floor y = y0 + f x of a cell turned by rho have s = -f = tan(rho)
    edges = ((left_points, 1.0, "left_wall"), (right_points, 1.0, "right_wall"), (floor_points, -1.0, "floor"))
    slopes = [sign * _fit_slope(points) for points, sign, name in edges if found[name] and len(points) >= 3]
    rotation_deg = float(np.rad2deg(np.arctan(np.mean(slopes)))) if slopes else 0.0
    return left, right, floor, found, rotation_deg


def _fit_slope(points):
    """Slope of a least-squares line through (along, position) points, refitted without outliers (> 3 px)."""
    along, position = np.asarray(points, dtype=float).T
    slope, intercept = np.polyfit(along, position, 1)
    keep = np.abs(position - (intercept + slope * along)) <= 3.0
    if keep.sum() >= 3:
        slope, intercept = np.polyfit(along[keep], position[keep], 1)
    return float(slope)


def find_cell(image):
    """Find the side walls and the floor of the cell in a photo, and the camera's tilt.

    The edges are first found on the photo as it is; if the walls and floor lean, the photo is
    turned level by the tilt their strips show and the edges are found again there, where the
    whole-image profiles are sharp; the origin is then turned back into the photo's pixels.

    Parameters
    ----------
    image : numpy.ndarray
        2-D grey photo, background bright (as from :func:`rodvision.detection.imageio.load_photo`).

    Returns
    -------
    Cell

    Raises
    ------
    InputError
        The image is not 2-D or is too small to hold a cell.
    """
    import cv2

    image = np.asarray(image, dtype=np.float32)
    if image.ndim != 2 or min(image.shape) < 4:
        raise InputError(f"image: expected a 2-D photo at least 4 x 4 pixels, got shape {image.shape}")
    rows, cols = image.shape
    left, right, floor, found, rotation_deg = _level_cell_edges(image)
    origin = (left, floor)
    if abs(rotation_deg) > MIN_ROTATION_DEG:
        # cv2 turns counter-clockwise as seen for a positive angle, about pixel centres
        to_level = cv2.getRotationMatrix2D(((cols - 1) / 2.0, (rows - 1) / 2.0), -rotation_deg, 1.0)
        level = cv2.warpAffine(image, to_level, (cols, rows), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        left, right, floor, found, residual_deg = _level_cell_edges(level)
        origin = cv2.invertAffineTransform(to_level) @ np.array([left, floor, 1.0])
        rotation_deg += residual_deg
    return Cell(
        origin_x_px=float(origin[0]),
        origin_y_px=float(origin[1]),
        width_px=float(right - left),
        rotation_deg=float(rotation_deg),
        shape_px=(rows, cols),
        found=found,
    )


def mirror_outside_cell(image, cell):
    """The photo with everything outside the cell replaced by the cell's mirror image.

    Each wall and the floor becomes a mirror: a pixel at some distance beyond it takes the
    (interpolated) value at that distance inside. The edge of a dark band, which a ridge filter
    would take for the side of a bright line, disappears, while the illumination, the noise and
    the rods touching the walls look as they do elsewhere. The cell's interior is unchanged.
    Only the strips that hold the outside are remapped, so the memory cost stays small.
    """
    import cv2

    image = np.asarray(image, dtype=np.float32)
    out = image.copy()
    rows, cols = cell.shape_px
    frame = cell.frame()
    (l0, l1), (r0, r1), (f0, f1) = cell.edges_px()
    left_stop = int(np.clip(np.ceil(max(l0[0], l1[0], -0.5)) + 2, 0, cols))
    right_start = int(np.clip(np.floor(min(r0[0], r1[0], cols - 0.5)) - 1, 0, cols))
    floor_start = int(np.clip(np.floor(min(f0[1], f1[1], rows - 0.5)) - 1, 0, rows))
    blocks = [(slice(0, rows), slice(0, left_stop)), (slice(0, rows), slice(right_start, cols)),
              (slice(floor_start, rows), slice(0, cols))]
    for rows_block, cols_block in blocks:
        x_px, y_px = cell.cell_xy_px(rows_block, cols_block)
        outside = (x_px < 0) | (x_px > cell.width_px) | (y_px < 0)
        if not outside.any():
            continue
        x_px = np.where(x_px < 0, -x_px, np.where(x_px > cell.width_px, 2 * cell.width_px - x_px, x_px))
        y_px = np.abs(y_px)
        map_x, map_y = frame.pile_to_pixel_xy(x_px, y_px)
        mirrored = cv2.remap(image, map_x.astype(np.float32), map_y.astype(np.float32), cv2.INTER_LINEAR,
                             borderMode=cv2.BORDER_REFLECT)
        block = out[rows_block, cols_block]
        block[outside] = mirrored[outside]
    return out


def surface_rows(image, interior, diameter_px):
    """For each image column, the first row that holds a rod inside the cell (inf where none).

    Rod pixels are found (see the module notes) on a copy of the photo shrunk by about half a
    diameter (the surface needs no finer detail), and specks narrower than half a diameter are
    opened away; the rows are given back in the photo's pixels.
    """
    import cv2

    from rodvision.detection.ridges import normalise_illumination

    rows, cols = interior.shape
    factor = max(1, int(diameter_px // 2))
    small_shape = (max(rows // factor, 1), max(cols // factor, 1))
    def shrink(array):
        return cv2.resize(array, small_shape[::-1], interpolation=cv2.INTER_AREA)

    small_interior = shrink(interior.astype(np.float32)) > 0.999
    top_small = np.full(small_shape[1], np.inf)
    rows_in = np.flatnonzero(small_interior.any(axis=1))
    cols_in = np.flatnonzero(small_interior.any(axis=0))
    if rows_in.size >= 2 and cols_in.size >= 2:
        window = (slice(rows_in[0], rows_in[-1] + 1), slice(cols_in[0], cols_in[-1] + 1))
        small_d = diameter_px / factor
        inner = normalise_illumination(shrink(np.asarray(image, dtype=np.float32))[window], 4.0 * small_d)
        smooth = cv2.GaussianBlur(inner, (0, 0), max(0.5 * small_d, 0.5))
        dark = ((smooth < ROD_DARKNESS) & small_interior[window]).astype(np.uint8)
        speck = max(int(round(0.5 * small_d)), 1)
        dark = cv2.morphologyEx(dark, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (speck, speck)))
        has_rod = dark.any(axis=0)
        top_small[window[1]] = np.where(has_rod, rows_in[0] + np.argmax(dark, axis=0), np.inf)
    small_col = np.minimum(np.arange(cols) // factor, small_shape[1] - 1)
    return top_small[small_col] * factor


def find_pile_region(image, diameter_px, cell=None, interior=None):
    """Find the pile in a photo and build the map from its pixels to pile coordinates.

    Parameters
    ----------
    image : numpy.ndarray
        2-D grey photo, background bright.
    diameter_px : float
        Calibrated rod diameter in pixels: the scale of the frame.
    cell : Cell, optional
        The cell, if already found by :func:`find_cell`.
    interior : numpy.ndarray of bool, optional
        ``cell.interior_mask()``, if already worked out (then ``cell`` must be given).

    Returns
    -------
    PileRegion

    Raises
    ------
    InputError
        ``diameter_px`` is not a positive number, or the image is unusable.
    """
    if diameter_px is None:
        raise InputError("diameter_px: must be given (a positive number of pixels)")
    check_size_px("diameter_px", diameter_px)
    cell = find_cell(image) if cell is None else cell
    rows, cols = cell.shape_px
    interior = cell.interior_mask() if interior is None else interior
    top_row = surface_rows(image, interior, diameter_px)
    floor_y_px = cell.floor_y_px(np.arange(cols))
    surface_y_px = np.where(interior.any(axis=0), np.minimum(top_row - 0.5, floor_y_px), np.nan)
    row_index = np.arange(rows)[:, None]
    pile_mask = interior & (row_index >= np.nan_to_num(surface_y_px, nan=np.inf)[None, :])
    return PileRegion(
        cell=cell,
        frame=cell.frame(diameter_px),
        surface_y_px=surface_y_px,
        pile_mask=pile_mask,
        box_width_d=cell.width_px / diameter_px,
    )
