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

The free surface is the top envelope of the rods: in each column between the walls, the highest
pixel that belongs to a rod (the photo, freed of its illumination and smoothed over half a
diameter, darker than 3/4 of the background), after dropping specks smaller than a rod's
cross-section.

The camera is taken as level (no rotation is estimated).
"""

from dataclasses import dataclass

import numpy as np

from rodsim.errors import InputError
from rodsim.frame import ImageFrame

BAND_QUANTILE = 95
"""Percentile of each row or column that the band profiles use (a band is dark all along)."""
MIN_BAND_CONTRAST = 0.2
"""A band must be at least this fraction darker than the bright level of its profile."""
ROD_DARKNESS = 0.75
"""A smoothed pixel darker than this fraction of the background belongs to a rod."""


@dataclass(frozen=True)
class Cell:
    """The inner edges of the cell in pixels (origin at the centre of the top-left pixel).

    Attributes
    ----------
    left_x_px, right_x_px : float
        Inner edges of the left and right walls.
    floor_y_px : float
        Top edge of the floor (y down).
    shape_px : tuple of int
        Image (rows, columns).
    found : dict
        ``left_wall``, ``right_wall``, ``floor``: whether each was seen (else it is the image edge).
    """

    left_x_px: float
    right_x_px: float
    floor_y_px: float
    shape_px: tuple
    found: dict

    def interior_mask(self):
        """Boolean image: pixels whose centre lies between the walls and above the floor."""
        rows, cols = self.shape_px
        inside_x = (np.arange(cols) > self.left_x_px) & (np.arange(cols) < self.right_x_px)
        above_floor = np.arange(rows) < self.floor_y_px
        return above_floor[:, None] & inside_x[None, :]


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
        """Plain values for summaries: the edges, what was found, the frame and the box width."""
        cell = self.cell
        return {
            "left_wall_x_px": cell.left_x_px,
            "right_wall_x_px": cell.right_x_px,
            "floor_y_px": cell.floor_y_px,
            **{f"{name}_found": value for name, value in cell.found.items()},
            "box_width_d": self.box_width_d,
            "frame": self.frame.to_dict(),
        }


def _dark_runs(profile):
    """Runs of a profile below half way between its dark and bright levels.

    Returns a list of (first, last) index pairs (inclusive) and the threshold; no runs when the
    darkest value is not at least :data:`MIN_BAND_CONTRAST` below the bright level (the median).
    """
    bright, dark = float(np.median(profile)), float(profile.min())
    threshold = 0.5 * (bright + dark)
    if bright <= 0 or bright - dark < MIN_BAND_CONTRAST * bright:
        return [], threshold
    below = np.concatenate([[False], profile < threshold, [False]])
    starts = np.flatnonzero(~below[:-1] & below[1:])
    ends = np.flatnonzero(below[:-1] & ~below[1:]) - 1
    return list(zip(starts.tolist(), ends.tolist())), threshold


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
    near_bright = profile[min(start, stop) : max(start, stop)]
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
    runs, _ = _dark_runs(profile)
    n = len(profile)
    first_edge = last_edge = None
    if runs and runs[0][1] < n / 2 and runs[0][1] + 1 < n:
        first_edge = _inner_edge(profile, runs[0], +1)
    if runs and runs[-1][0] > n / 2 and runs[-1][0] >= 1:
        last_edge = _inner_edge(profile, runs[-1], -1)
    return first_edge, last_edge


def find_cell(image):
    """Find the side walls and the floor of the cell in a photo.

    Parameters
    ----------
    image : numpy.ndarray
        2-D grey photo, background bright (as from :func:`rodvision.imageio.load_photo`).

    Returns
    -------
    Cell

    Raises
    ------
    InputError
        The image is not 2-D or is too small to hold a cell.
    """
    image = np.asarray(image, dtype=np.float32)
    if image.ndim != 2 or min(image.shape) < 4:
        raise InputError(f"image: expected a 2-D photo at least 4 x 4 pixels, got shape {image.shape}")
    rows, cols = image.shape
    left, right = _band_edges(np.percentile(image, BAND_QUANTILE, axis=0))
    found = {"left_wall": left is not None, "right_wall": right is not None}
    left = -0.5 if left is None else left
    right = cols - 0.5 if right is None else right
    between_walls = image[:, int(np.ceil(left)) : int(np.floor(right)) + 1]
    _, floor = _band_edges(np.percentile(between_walls, BAND_QUANTILE, axis=1))
    found["floor"] = floor is not None
    floor = rows - 0.5 if floor is None else floor
    return Cell(left_x_px=left, right_x_px=right, floor_y_px=floor, shape_px=(rows, cols), found=found)


def mirror_outside_cell(image, cell):
    """The photo with everything outside the cell replaced by the cell's mirror image.

    Each wall and the floor becomes a mirror: a pixel at some distance beyond it takes the value
    of the pixel at that distance inside. The edge of a dark band, which a ridge filter would
    take for the side of a bright line, disappears, while the illumination, the noise and the
    rods touching the walls look as they do elsewhere. The cell's interior is unchanged.
    """
    image = np.asarray(image)
    rows, cols = cell.shape_px
    first_col = min(max(int(np.ceil(cell.left_x_px)), 0), cols - 1)
    last_col = max(min(int(np.floor(cell.right_x_px)), cols - 1), first_col)
    last_row = min(max(int(np.floor(cell.floor_y_px)), 0), rows - 1)
    inside = image[: last_row + 1, first_col : last_col + 1]
    return np.pad(inside, ((0, rows - 1 - last_row), (first_col, cols - 1 - last_col)), mode="symmetric")


def rod_pixels(image, cell, diameter_px):
    """Boolean image of the pixels inside the cell that belong to rods (see the module notes)."""
    import cv2
    from scipy import ndimage

    from rodvision.ridges import normalise_illumination

    mask = cell.interior_mask()
    rows_in = np.flatnonzero(mask.any(axis=1))
    cols_in = np.flatnonzero(mask.any(axis=0))
    rods = np.zeros(cell.shape_px, dtype=bool)
    if rows_in.size < 2 or cols_in.size < 2:
        return rods
    window = (slice(rows_in[0], rows_in[-1] + 1), slice(cols_in[0], cols_in[-1] + 1))
    inner = normalise_illumination(np.asarray(image, dtype=np.float32)[window], 4.0 * diameter_px)
    smooth = cv2.GaussianBlur(inner, (0, 0), max(0.5 * diameter_px, 0.5))
    dark = smooth < ROD_DARKNESS
    labels, n_labels = ndimage.label(dark)
    if n_labels:
        sizes = np.bincount(labels.ravel())
        big = sizes >= max(diameter_px**2, 4.0)
        big[0] = False
        dark = big[labels]
    rods[window] = dark
    return rods & mask


def find_pile_region(image, diameter_px, cell=None):
    """Find the pile in a photo and build the map from its pixels to pile coordinates.

    Parameters
    ----------
    image : numpy.ndarray
        2-D grey photo, background bright.
    diameter_px : float
        Calibrated rod diameter in pixels: the scale of the frame.
    cell : Cell, optional
        The cell, if already found by :func:`find_cell`.

    Returns
    -------
    PileRegion

    Raises
    ------
    InputError
        ``diameter_px`` is not a positive number, or the image is unusable.
    """
    if not np.isfinite(diameter_px) or diameter_px <= 0:
        raise InputError(f"diameter_px: must be a positive number of pixels, got {diameter_px!r}")
    cell = find_cell(image) if cell is None else cell
    rods = rod_pixels(image, cell, diameter_px)
    rows, cols = cell.shape_px
    has_rod = rods.any(axis=0)
    top_row = np.where(has_rod, np.argmax(rods, axis=0), np.inf).astype(float)
    inside_x = cell.interior_mask().any(axis=0)
    surface_y_px = np.where(inside_x, np.minimum(top_row - 0.5, cell.floor_y_px), np.nan)
    row_index = np.arange(rows)[:, None]
    pile_mask = cell.interior_mask() & (row_index >= np.nan_to_num(surface_y_px, nan=np.inf)[None, :])
    frame = ImageFrame(px_per_d=float(diameter_px), origin_x_px=cell.left_x_px, origin_y_px=cell.floor_y_px)
    box_width_d = (cell.right_x_px - cell.left_x_px) / diameter_px
    return PileRegion(cell=cell, frame=frame, surface_y_px=surface_y_px, pile_mask=pile_mask, box_width_d=box_width_d)
