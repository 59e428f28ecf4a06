"""Find the cell and the pile in a photo: side walls, floor, free surface, and the pixel map.

The cell's walls and floor show as bands darker than the background (opaque plate edges, or
the bands the renderer draws), or brighter in a front-lit photo: whole columns, or whole rows,
that stay dark. Rods never do, because the light passes through their axial line and through
the gaps between them. A band is looked for in strips (rows for the walls, columns for the
floor) on a profile of the strip's 95th percentile along each column (walls) or each row
(floor): the band is where that profile falls below half way between its dark and its bright
level, and its inner edge is where the profile crosses a level between the band's own and the
background's (a quarter of the way up in strips, where a rod may lie against the band; half way
on the whole photo). In each strip the left wall is the left-most band in the left half, the
right wall the right-most in the right half and the floor the lowest in the bottom half.

An edge is reported only where the photo shows one, a long straight band edge, distinct from
rods (they are much shorter and lie at any angle). Each of the left wall, right wall and floor
is found, or not, on its own, when the edge points of its strips lie on one line that

- leans by at most :data:`MAX_ROTATION_DEG` from the image axes (the camera is nearly level;
  rods lie at any angle), and by at most :data:`MAX_LEVEL_TILT_DEG` once the photo is turned
  level by the tilt of the edges found (the edges of one cell agree);
- lies inside the photo along at least :data:`MIN_VISIBLE_FRACTION` of the image height
  (walls) or of the width between the walls (floor), and holds, within
  :data:`EDGE_TOLERANCE_PX`, points that span at least :data:`MIN_SPAN_FRACTION` of that
  stretch: a wall crosses the whole photo (or leaves it at a side when the camera is turned),
  where a rod of L = 60 D spans 300 px at 5 px/D, half of a 600 px side;
- is dark just outside its line in at least :data:`MIN_COVER_FRACTION` of the strips along that
  span (where a rod lies against the band, its edge is hidden but the band is there), and holds
  an edge point in :data:`MIN_EDGE_POINTS` strips at least: a wall is dark all along, aligned
  rods line up only piecewise.

No criterion is in D: the cell is found before the rods are measured. Bright bands (a
front-lit photo) are looked for too when the dark ones do not show all three edges, and kept
when they show more (or only one polarity, if the caller says which). A side that is not found
is taken at the image edge.

The camera rotation comes from the edges found, and only from them (never from the rods): the
walls' slope dx/dy and the floor's slope -dy/dx, of lines fitted through their strips' edge
points, are each tan(rotation), and their mean is taken, each weighted by the inverse square of its
slope's standard error (a long straight edge counts more than a short one with rods lying on it). With no edge found it is 0 and
reported as not found (:attr:`Cell.rotation_source` ``"none"``); a rotation given by the caller
overrides it. If the cell leans, the photo is turned level by that angle and the edges are
measured again there.

A photo that shows no wall and no floor (a crop inside the pile) is a window of the pile: the
pile region is the whole photo, and pile coordinates have their origin at the photo's lower-left
corner, x to the right along its bottom edge, y up; the box width is the photo's width. With
only some edges in view, each coordinate that misses its edge is taken from the photo's edge in
the same way.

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
from rodvision.detection.ridges import normalise_illumination

BAND_QUANTILE = 95
"""Percentile of each row or column that the band profiles use (a band is dark all along)."""
PROFILE_SAMPLES = 512
"""Lines a band profile samples at most (evenly spaced), to keep large photos quick."""
MIN_BAND_CONTRAST = 0.2
"""A band must be at least this fraction darker than the bright level of its profile."""
ROD_DARKNESS = 0.75
"""A smoothed pixel darker than this fraction of the background belongs to a rod."""


STRIP_PX = 64
"""Most height (walls) or width (floor) of the strips in which the edges are found, in pixels."""
STRIP_EDGE_LEVEL = 0.25
"""In a strip the band's edge is where the profile rises this fraction of the way from the band to
the background: a rod lying against the band, lighter than the band, is not taken for part of it."""
MIN_STRIPS = 6
"""A strip is at most this fraction of the side it cuts, so that a small photo gives enough points."""
MIN_STRIP_PX = 8
"""Least strip, in pixels: its percentile profile must still see past the noise."""
MAX_ROTATION_DEG = 10.0
"""A wall or the floor leans by at most this from the image axes: the camera is nearly level, rods lie any way."""
EDGE_TOLERANCE_PX = 3.0
"""Edge points of one straight band lie this close to its line (a tilted band's strips scatter by 2 px); rods' by D or more."""
MIN_VISIBLE_FRACTION = 0.5
"""A wall's line lies inside the photo along this fraction of its height at least, the floor's of the width between the walls."""
MIN_SPAN_FRACTION = 0.7
"""A band's points span this fraction of the stretch where its line lies inside the photo: much longer than rods."""
MIN_COVER_FRACTION = 0.9
"""Of the strips along that span, this fraction is dark just outside the line: a wall is dark all along, aligned rods only piecewise."""
FIT_TOLERANCE_PX = 1.0
"""An edge point this close to the fitted line is never an outlier: sub-pixel edges on a level photo."""
MAX_LEVEL_TILT_DEG = 1.0
"""On the photo turned level by the edges' tilt each edge lies level within this: one camera's edges agree to 0.3 deg."""
MIN_EDGE_POINTS = 4
"""An edge is a line through at least this many strips' points: three rod edges fall in line by chance too often."""
MAX_GIVEN_ROTATION_DEG = 45.0
"""A camera rotation given by the caller is at most this: beyond it the walls and the floor swap roles."""
EDGE_NOISE_PX = 0.1
"""Least spread of a band's edge points about their line: sub-pixel edges are not surer than this."""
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
        pixel, y down); where a wall or the floor is not seen, the photo's left or bottom edge
        stands in for it (with neither seen: the photo's lower-left corner, -0.5, rows - 0.5).
    width_px : float
        Distance between the walls, in pixels (to the photo's edge for a wall not seen).
    rotation_deg : float
        Camera rotation: the cell appears turned counter-clockwise by this angle, as seen.
        0 when it was neither found nor given.
    shape_px : tuple of int
        Image (rows, columns).
    found : dict
        ``left_wall``, ``right_wall``, ``floor``: whether each was seen (else it is the image
        edge: with none seen the cell is the whole photo, origin at its lower-left corner).
    rotation_source : {"walls", "given", "none"}
        Where the rotation came from: the edges found, the caller, or nowhere (then it is 0).
    polarity : {"dark", "bright", "none"}
        Whether the edges found are of bands darker or brighter (front-lit) than the background.
    """

    origin_x_px: float
    origin_y_px: float
    width_px: float
    rotation_deg: float
    shape_px: tuple
    found: dict
    rotation_source: str = "given"
    polarity: str = "dark"

    @property
    def rotation_found(self):
        """True when the rotation was measured on walls or floor seen in the photo."""
        return self.rotation_source == "walls"

    @property
    def is_window(self):
        """True when no wall and no floor is seen: the photo is a window inside the pile."""
        return not any(self.found.values())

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
        Origin at the floor at the left wall (the photo's bottom or left edge for one not seen:
        its lower-left corner in a window of the pile), scale the calibrated diameter (pixels
        per D), y up.
    surface_y_px : numpy.ndarray
        For each image column, the pixel row of the free surface (the floor where there are no
        rods; NaN outside the walls; the photo's top edge, -0.5, in a window of the pile).
    pile_mask : numpy.ndarray
        Boolean image: inside the cell and below the free surface (all of a window).
    box_width_d : float
        Distance between the walls in D (to the photo's edge for a wall not seen).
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
            "rotation_found": cell.rotation_found,
            "rotation_source": cell.rotation_source,
            **{f"{name}_found": value for name, value in cell.found.items()},
            # the measures that need the walls or the floor are relative to the photo without them
            "x_from": "left_wall" if cell.found["left_wall"] else "photo_edge",
            "y_from": "floor" if cell.found["floor"] else "photo_edge",
            "box_width_from": "walls" if cell.found["left_wall"] and cell.found["right_wall"] else "photo",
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


def _dark_mask(profile):
    """Where a profile lies below half way between its dark and bright levels (the median); all
    False when the darkest value is not at least :data:`MIN_BAND_CONTRAST` below the bright level."""
    bright, dark = float(np.median(profile)), float(profile.min())
    if bright <= 0 or bright - dark < MIN_BAND_CONTRAST * bright:
        return np.zeros(profile.shape, bool)
    return profile < 0.5 * (bright + dark)


def _dark_runs(profile):
    """Runs of a profile's :func:`_dark_mask`: a list of (first, last) index pairs (inclusive)."""
    below = np.concatenate([[False], _dark_mask(profile), [False]])
    starts = np.flatnonzero(~below[:-1] & below[1:])
    ends = np.flatnonzero(below[:-1] & ~below[1:]) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def _crossing(profile, inside, outside, threshold):
    """Sub-pixel position between neighbouring samples ``inside`` (dark) and ``outside`` (bright)."""
    dark, bright = profile[inside], profile[outside]
    fraction = (threshold - dark) / (bright - dark) if bright > dark else 0.5
    return inside + (outside - inside) * float(np.clip(fraction, 0.0, 1.0))


def _inner_edge(profile, run, step, level=0.5):
    """Sub-pixel inner edge of a dark run, going out of it in direction ``step`` (+1 or -1).

    The edge is where the profile, going out from the middle of the band's far half, crosses
    the ``level`` (a fraction: half way by default) between the band's own dark level (the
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
    dark = float(np.median(far_half))
    threshold = dark + level * (float(np.median(near_bright)) - dark)
    index = first + (width - 1) // 4 if step > 0 else last - (width - 1) // 4
    while 0 <= index + step < len(profile) and not profile[index] < threshold <= profile[index + step]:
        index += step
    if not 0 <= index + step < len(profile):
        return None
    return _crossing(profile, index, index + step, threshold)


def _band_edges(profile, level=0.5):
    """Inner edges of the first-side and last-side bands of a profile, or None for each not found.

    The first-side band is the first run in the first half (its edge is where it ends), the
    last-side band the last run in the second half (its edge is where it begins); ``level`` as
    for :func:`_inner_edge`.
    """
    runs = _dark_runs(profile)
    n = len(profile)
    first_edge = last_edge = None
    if runs and runs[0][1] < n / 2 and runs[0][1] + 1 < n:
        first_edge = _inner_edge(profile, runs[0], +1, level)
    if runs and runs[-1][0] > n / 2 and runs[-1][0] >= 1:
        last_edge = _inner_edge(profile, runs[-1], -1, level)
    return first_edge, last_edge


def _strip_px(extent):
    """Strip size for a side of ``extent`` pixels: :data:`STRIP_PX` at most, a
    :data:`MIN_STRIPS`-th of the side on small photos, :data:`MIN_STRIP_PX` at least."""
    return int(np.clip(int(extent) // MIN_STRIPS, MIN_STRIP_PX, STRIP_PX))


def _strip_edges(image, axis, first, last, strip_px, seen=None):
    """Edge points of the bands in strips across ``image``.

    For ``axis=0`` the strips are bands of ``strip_px`` rows (from row ``first`` to ``last``) and
    the edges are the walls' (returned as lists of (row, column) for the first-side and
    last-side band); for ``axis=1`` the strips are bands of columns and the edge is the floor's
    (last side). The edges are taken at :data:`STRIP_EDGE_LEVEL`. ``seen`` (boolean image, optional) marks the pixels the camera saw: an edge
    with unseen pixels within :data:`EDGE_TOLERANCE_PX` of it in its strip is dropped.
    Also returns each strip's centre and :func:`_dark_mask` of its profile (a list of pairs).
    """
    first_points, last_points, strips = [], [], []
    for start in range(int(first), int(last) + 1 - strip_px // 2, strip_px):
        stop = min(start + strip_px, int(last) + 1)
        block = image[start:stop] if axis == 0 else image[:, start:stop]
        centre = 0.5 * (start + stop - 1)
        profile = _profile(block, axis)
        strips.append((centre, _dark_mask(profile)))
        for edge, points in zip(_band_edges(profile, STRIP_EDGE_LEVEL), (first_points, last_points)):
            if edge is not None and (seen is None or _all_seen(seen, axis, start, stop, edge)):
                points.append((centre, edge))
    return first_points, last_points, strips


def _all_seen(seen, axis, start, stop, edge):
    """Whether the pixels of a strip within :data:`EDGE_TOLERANCE_PX` of an edge in it were all seen."""
    near = slice(max(int(np.floor(edge - EDGE_TOLERANCE_PX)), 0), int(np.ceil(edge + EDGE_TOLERANCE_PX)) + 1)
    return bool(seen[start:stop, near].all() if axis == 0 else seen[near, start:stop].all())


@dataclass(frozen=True)
class _Line:
    """A straight band edge: position = intercept + slope * along (pixels), through ``points``."""

    slope: float
    intercept: float
    points: np.ndarray

    def near(self, points):
        """The (along, position) points within :data:`EDGE_TOLERANCE_PX` of the line."""
        points = np.asarray(points, dtype=float).reshape(-1, 2)
        return points[np.abs(points[:, 1] - (self.intercept + self.slope * points[:, 0])) <= EDGE_TOLERANCE_PX]

    def position(self):
        """Where the edge is on the whole side: the median of its points' positions."""
        return float(np.median(self.points[:, 1]))


def _straight_edge(points, along_px, across_px, strip_px, known=False, level=False, strips=(), outward=0):
    """The line that the edge points of a band's strips make, or None where they make none.

    ``points`` are (along, position) pairs from strips over ``along_px`` = (first, last) pixel
    along the side; positions lie in [0, ``across_px``). The line through two of the points that
    most points lie near (within :data:`EDGE_TOLERANCE_PX`, leaning at most
    :data:`MAX_ROTATION_DEG`) is fitted again to those points; it is an edge when it lies inside
    the photo along :data:`MIN_VISIBLE_FRACTION` of the side at least, its points span
    :data:`MIN_SPAN_FRACTION` of that stretch and :data:`MIN_COVER_FRACTION` of the strips along
    their span are dark just outside the line (by ``outward`` x :data:`EDGE_TOLERANCE_PX`, in
    ``strips`` from :func:`_strip_edges`): a rod lying against a wall hides its edge in a strip,
    but the band is there (see the module notes). An
    edge ``known`` to be there (found before the photo was turned level, which leaves strips
    unseen) needs three points on the line only. On a ``level`` photo (turned level by the
    edges' tilt) the line must lean by :data:`MAX_LEVEL_TILT_DEG` at most.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    min_points = 3 if known else MIN_EDGE_POINTS
    if len(points) < min_points:
        return None
    along, position = points.T
    first, second = np.triu_indices(len(points), 1)
    slopes = (position[second] - position[first]) / (along[second] - along[first])
    max_slope = np.tan(np.deg2rad(MAX_LEVEL_TILT_DEG if level else MAX_ROTATION_DEG))
    offsets = position[None, :] - (position[first, None] + slopes[:, None] * (along[None, :] - along[first, None]))
    counts = np.where(np.abs(slopes) <= max_slope, (np.abs(offsets) <= EDGE_TOLERANCE_PX).sum(axis=1), 0)
    best = int(np.argmax(counts))
    if counts[best] < min_points:
        return None
    near = np.abs(offsets[best]) <= EDGE_TOLERANCE_PX
    slope, intercept = np.polyfit(along[near], position[near], 1)
    line = _Line(float(slope), float(intercept), points)
    kept = line.near(points)
    if len(kept) < min_points or abs(slope) > max_slope:
        return None
    if not known:
        along = np.arange(along_px[0], along_px[1] + 1)
        inside = (0 <= line.intercept + line.slope * along) & (line.intercept + line.slope * along <= across_px - 1)
        visible_px = int(inside.sum())
        span_px = kept[:, 0].max() - kept[:, 0].min() + strip_px
        if visible_px < MIN_VISIBLE_FRACTION * along.size or span_px < MIN_SPAN_FRACTION * visible_px \
                or _covered_strips(_Line(line.slope, line.intercept, kept), points, strips, outward) \
                < MIN_COVER_FRACTION * span_px / strip_px:
            return None
    return _Line(line.slope, line.intercept, kept)


def _covered_strips(line, points, strips, outward):
    """How many strips between the first and last of the line's points show the band reaching
    the line: dark just outside it, with the strip's edge on it or farther in (a rod against the
    band); at least as many as hold a point on the line."""
    first, last = line.points[:, 0].min(), line.points[:, 0].max()
    edge_at = dict(map(tuple, points))
    covered = 0
    for centre, mask in strips:
        if first <= centre <= last and centre in edge_at:
            at_line = line.intercept + line.slope * centre
            probe = int(np.clip(round(at_line + outward * EDGE_TOLERANCE_PX), 0, mask.size - 1))
            covered += bool(mask[probe]) and outward * (edge_at[centre] - at_line) <= EDGE_TOLERANCE_PX
    return max(covered, len(line.points))


def _robust_residuals(points):
    """Distances of (along, position) points from their robust line (the median of the slopes
    between pairs of points, through the median offset), and that slope."""
    along, position = np.asarray(points, dtype=float).T
    first, second = np.triu_indices(len(along), 1)
    median_slope = float(np.median((position[second] - position[first]) / (along[second] - along[first])))
    offset = position - median_slope * along
    return np.abs(offset - np.median(offset)), median_slope



def _edge_at(profile_edge, line, outside_px):
    """An edge's position: the whole-image profile's where it lies on the line found in the
    strips (sharpest on a level photo), else the line's; ``outside_px`` (an image edge) when no
    line was found."""
    if line is None:
        return outside_px
    if profile_edge is not None and len(line.near([(along, profile_edge) for along in line.points[:, 0]])) > 0:
        return profile_edge
    return line.position()


def _cell_edges(image, seen=None, known=None, level=False):
    """Edges of the cell in a photo with dark bands, and the tilts they show.

    ``seen`` (boolean image, optional) marks the pixels the camera saw (a photo turned level
    has corners it did not see); ``known`` (a ``found`` dict, optional) the edges found before
    it was turned; ``level`` whether it is turned level by their tilt (see :func:`_straight_edge`).
    Returns the left wall x, the right wall x, the floor y (pixels; an image
    edge where none is found), the ``found`` dict, and for each edge found whose strips give
    three points or more its tilt in degrees and the standard error of its slope (a list of pairs).
    """
    rows, cols = image.shape
    known = {"left_wall": False, "right_wall": False, "floor": False} if known is None else known
    wall_strip_px = _strip_px(rows)
    left_points, right_points, wall_strips = _strip_edges(image, 0, 0, rows - 1, wall_strip_px, seen)
    left_line, right_line = (_straight_edge(points, (0, rows - 1), cols, wall_strip_px, known[name], level, wall_strips, outward)
                             for points, name, outward in ((left_points, "left_wall", -1), (right_points, "right_wall", 1)))
    profile_left, profile_right = _band_edges(_profile(image, 0))
    left = _edge_at(profile_left, left_line, -0.5)
    right = _edge_at(profile_right, right_line, cols - 0.5)
    if right - left < 2 * MIN_STRIP_PX:  # "walls" with no room between them are not a cell's
        left_line = right_line = None
        left, right = -0.5, cols - 0.5
    first_col, last_col = int(np.ceil(left)), int(np.floor(right))
    floor_strip_px = _strip_px(last_col - first_col + 1)
    _, floor_points, floor_strips = _strip_edges(image, 1, first_col, last_col, floor_strip_px, seen)
    floor_line = _straight_edge(floor_points, (first_col, last_col), rows, floor_strip_px, known["floor"], level,
                                floor_strips, 1)
    _, profile_floor = _band_edges(_profile(image[:, first_col : last_col + 1], 1))
    floor = _edge_at(profile_floor, floor_line, rows - 0.5)
    found = {"left_wall": left_line is not None, "right_wall": right_line is not None, "floor": floor_line is not None}
    # the walls' tilt from strips that stop at the floor (below it the wall bands merge with its band)
    left_points, right_points, _ = _strip_edges(image, 0, 0, floor - 1, wall_strip_px, seen) if any(found.values()) else ([], [], [])
    # a wall x = x0 + s y and the floor y = y0 + f x of a cell turned by rho have s = -f = tan(rho)
    edges = ((left_line, left_points, 1.0), (right_line, right_points, 1.0), (floor_line, floor_points, -1.0))
    tilts = []
    for line, points, sign in edges:
        kept = [] if line is None else line.near(points)
        if len(kept) >= 3:
            slope, slope_se = _fit_slope(kept)
            tilts.append((float(np.rad2deg(np.arctan(sign * slope))), slope_se))
    return left, right, floor, found, tilts


def _fit_slope(points):
    """Slope of a least-squares line through (along, position) points, without the outliers, and
    its standard error.

    The points are first fitted robustly (the median of the slopes between pairs of points); an
    outlier (a rod against a wall widens the band in its strip) then lies farther from that line
    than 3 robust standard deviations (1.4826 median absolute residuals) and than
    :data:`FIT_TOLERANCE_PX`, and the least-squares line is fitted to the others. The standard
    error is the residuals' spread (at least :data:`EDGE_NOISE_PX`) over the points' spread along
    the edge: a long edge tells the tilt better than a short one.
    """
    along, position = np.asarray(points, dtype=float).T
    residual, median_slope = _robust_residuals(points)
    keep = residual <= max(FIT_TOLERANCE_PX, 3.0 * 1.4826 * float(np.median(residual)))
    if keep.sum() < 3:
        keep = np.ones_like(keep)
        slope = median_slope
        spread_px = 1.4826 * float(np.median(residual))
    else:
        slope, intercept = np.polyfit(along[keep], position[keep], 1)
        spread_px = float(np.std(position[keep] - intercept - slope * along[keep], ddof=2))
    lever_px = float(np.sqrt(np.sum((along[keep] - along[keep].mean()) ** 2)))
    return float(slope), max(spread_px, EDGE_NOISE_PX) / max(lever_px, 1.0)


def _mean_tilt_deg(tilts):
    """The inverse-variance weighted mean of (tilt in degrees, standard error of its slope) pairs."""
    tilt_deg, slope_se = np.asarray(tilts, dtype=float).reshape(-1, 2).T
    return float(np.average(tilt_deg, weights=slope_se ** -2.0))


def find_cell(image, rotation_deg=None, polarity="auto"):
    """Find the side walls and the floor of the cell in a photo, and the camera's tilt.

    Each edge is reported only where the photo shows it (see the module notes); bands darker
    than the background are looked for first, and brighter ones (a front-lit photo) are kept
    instead when they show more edges. The edges are first found on the photo as it is; if
    they lean, the photo is turned level by the tilt they show and the edges are found again
    there, where the whole-image profiles are sharp; the origin is then turned back into the
    photo's pixels.

    Parameters
    ----------
    image : numpy.ndarray
        2-D grey photo (as from :func:`rodvision.detection.imageio.load_photo`).
    rotation_deg : float, optional
        The camera rotation (counter-clockwise as seen), if known: it overrides the one the
        edges show, and is used even where no edge is seen.
    polarity : {"auto", "dark", "bright"}
        The walls' and floor's bands: darker than the background (a backlit cell), brighter
        (front-lit), or either ("auto": dark unless bright ones show more edges).

    Returns
    -------
    Cell
        With no edge seen: the whole photo, origin at its lower-left pixel corner, rotation 0
        (or the one given).

    Raises
    ------
    InputError
        The image is not 2-D or is too small to hold a cell, ``rotation_deg`` is not a
        number within :data:`MAX_GIVEN_ROTATION_DEG`, or ``polarity`` is not one of the three.
    """
    image = np.asarray(image, dtype=np.float32)
    if image.ndim != 2 or min(image.shape) < 4:
        raise InputError(f"image: expected a 2-D photo at least 4 x 4 pixels, got shape {image.shape}")
    check_rotation_deg(rotation_deg)
    if polarity not in ("auto", "dark", "bright"):
        raise InputError(f"polarity: must be 'auto', 'dark' or 'bright', got {polarity!r}")
    if polarity != "bright":
        dark = _find_cell_with_bands(image, rotation_deg, "dark")
        if polarity == "dark" or all(dark.found.values()):
            return dark
    bright = _find_cell_with_bands(float(image.max()) + float(image.min()) - image, rotation_deg, "bright")
    if polarity == "bright":
        return bright
    return bright if sum(bright.found.values()) > sum(dark.found.values()) else dark


def check_rotation_deg(rotation_deg):
    """Raise :class:`InputError` unless ``rotation_deg`` is None or a number within :data:`MAX_GIVEN_ROTATION_DEG`."""
    if rotation_deg is None:
        return
    if isinstance(rotation_deg, bool) or not isinstance(rotation_deg, (int, float, np.number)) \
            or not abs(float(rotation_deg)) <= MAX_GIVEN_ROTATION_DEG:
        limit = f"{MAX_GIVEN_ROTATION_DEG:g}"
        raise InputError(f"rotation_deg: must be a number of degrees in [-{limit}, {limit}], "
                         f"got {rotation_deg!r}")


def _window_cell(rows, cols):
    """The cell of a photo that shows no edge: the whole photo, level, origin at its lower-left corner."""
    no_edge = {"left_wall": False, "right_wall": False, "floor": False}
    return Cell(origin_x_px=-0.5, origin_y_px=rows - 0.5, width_px=float(cols), rotation_deg=0.0, shape_px=(rows, cols),
                found=no_edge, rotation_source="none", polarity="none")


def _find_cell_with_bands(bands, rotation_deg, polarity):
    """:func:`find_cell` on a photo whose walls and floor, if any, are darker than its background."""
    import cv2

    rows, cols = bands.shape
    left, right, floor, found, tilts = _cell_edges(bands)
    if rotation_deg is None:
        source = "walls" if tilts else "none"
        rotation_deg = _mean_tilt_deg(tilts) if tilts else 0.0
    else:
        source, rotation_deg = "given", float(rotation_deg)
    origin = (left, floor)
    if abs(rotation_deg) > MIN_ROTATION_DEG:
        # cv2 turns counter-clockwise as seen for a positive angle, about pixel centres
        to_level = cv2.getRotationMatrix2D(((cols - 1) / 2.0, (rows - 1) / 2.0), -rotation_deg, 1.0)
        level = cv2.warpAffine(bands, to_level, (cols, rows), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        seen = cv2.warpAffine(np.ones_like(bands), to_level, (cols, rows), flags=cv2.INTER_LINEAR) > 0.999
        left, right, floor, found, residuals = _cell_edges(level, seen, found, level=source == "walls")
        origin = cv2.invertAffineTransform(to_level) @ np.array([left, floor, 1.0])
        if source == "walls":
            rotation_deg += _mean_tilt_deg(residuals) if residuals else 0.0
    if source == "walls" and not any(found.values()):  # the level photo shows no edge after all
        return _window_cell(rows, cols)
    return Cell(
        origin_x_px=float(origin[0]),
        origin_y_px=float(origin[1]),
        width_px=float(right - left),
        rotation_deg=float(rotation_deg),
        shape_px=(rows, cols),
        found=found,
        rotation_source=source,
        polarity=polarity if any(found.values()) else "none",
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
        For a photo that shows no wall and no floor (:attr:`Cell.is_window`) the pile is the
        whole photo (its top edge is taken for the free surface), origin at its lower-left corner.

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
    # a window inside the pile is pile up to its top edge (where a row of pixels begins)
    top_row = np.zeros(cols) if cell.is_window else surface_rows(image, interior, diameter_px)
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
