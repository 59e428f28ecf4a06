"""Exact geometry of two-dimensional rods: distance, overlap, floor and walls.

Every function here is a numba kernel (:data:`rodsim.jit.kernel`) so that the Monte-Carlo simulator
and the pile measures share one definition of a rod. Units are rod diameters D; angles are in
**radians** (the rod table holds degrees: convert with ``numpy.deg2rad``).

A rod is given by its centre ``(x, y)``, its angle ``theta`` counter-clockwise from horizontal,
its ``length`` (tip to tip, for every shape) and its ``diameter``. Two shapes:

``rectangle`` (code 0)
    a ``length`` x ``diameter`` rectangle: the 2-D shadow of a cut cylinder.
``spherocylinder`` (code 1)
    a straight part ``length - diameter`` long capped by two half discs of radius
    ``diameter / 2`` (the set of points within ``diameter / 2`` of the axis segment). A
    spherocylinder with ``length == diameter`` is a disc.

Distances are exact: for rectangles the closest distance between two separated convex polygons
is attained at a corner of one of them, so it is the smallest of the eight corner-to-rectangle
distances (each in closed form); overlap is the separating-axis test. For spherocylinders the
gap is the distance between the axis segments minus the two radii.
"""

import numpy as np

from rodsim.errors import InputError
from rodsim.jit import inner_kernel, kernel

SHAPES = {"rectangle": 0, "spherocylinder": 1}
RECTANGLE = SHAPES["rectangle"]
SPHEROCYLINDER = SHAPES["spherocylinder"]


def shape_code(name):
    """Return the kernel code of a shape name (see :data:`SHAPES`).

    Raises
    ------
    InputError
        ``name`` is not one of the known shapes.
    """
    if name not in SHAPES:
        raise InputError(f"shape: unknown rod shape {name!r}; choose one of {', '.join(SHAPES)}")
    return SHAPES[name]


# --------------------------------------------------------------------------- helpers


@kernel
def axis_half_length(length, diameter, shape):
    """Half length of the part of the rod's axis that the shape is built on.

    The rectangle is built on its full length; the spherocylinder on its straight part
    (``length - diameter``, never negative).
    """
    if shape == RECTANGLE:
        return 0.5 * length
    return 0.5 * max(length - diameter, 0.0)


@kernel
def bounding_radius(length, diameter, shape):
    """Radius of the smallest disc about the centre that holds the rod."""
    if shape == RECTANGLE:
        return 0.5 * np.hypot(length, diameter)
    return 0.5 * max(length, diameter)


@kernel
def half_extents(theta, length, diameter, shape):
    """Half width and half height of the rod's axis-aligned bounding box (exact).

    Returns
    -------
    (float, float)
        ``(hx, hy)``: the rod spans ``x - hx .. x + hx`` and ``y - hy .. y + hy``.
    """
    return half_extents_cs(np.cos(theta), np.sin(theta), length, diameter, shape)


@kernel
def half_extents_cs(c, s, length, diameter, shape):
    """:func:`half_extents` with the angle given by its cosine and sine."""
    c = abs(c)
    s = abs(s)
    if shape == RECTANGLE:
        hl = 0.5 * length
        hd = 0.5 * diameter
        return c * hl + s * hd, s * hl + c * hd
    ha = axis_half_length(length, diameter, shape)
    r = 0.5 * diameter
    return c * ha + r, s * ha + r


@kernel
def half_extents_of_all(theta, length, diameter, shape):
    """:func:`half_extents` of many rods (arrays of angles in radians, lengths, diameters)."""
    half_x = np.empty(theta.size)
    half_y = np.empty(theta.size)
    for k in range(theta.size):
        half_x[k], half_y[k] = half_extents(theta[k], length[k], diameter[k], shape)
    return half_x, half_y


@kernel
def lowest_point(y, theta, length, diameter, shape):
    """Height of the rod's lowest point (the floor is y = 0)."""
    return y - half_extents(theta, length, diameter, shape)[1]


@kernel
def point_segment_distance(px, py, ax, ay, bx, by):
    """Distance from point ``p`` to the segment ``a``-``b`` (which may be a single point)."""
    ux = bx - ax
    uy = by - ay
    length2 = ux * ux + uy * uy
    t = 0.0
    if length2 > 0.0:
        t = min(max(((px - ax) * ux + (py - ay) * uy) / length2, 0.0), 1.0)
    return np.hypot(px - ax - t * ux, py - ay - t * uy)


@kernel
def segment_distance(ax, ay, bx, by, cx, cy, dx, dy):
    """Distance between segments ``a``-``b`` and ``c``-``d``; 0.0 when they cross or touch."""
    abx = bx - ax
    aby = by - ay
    cdx = dx - cx
    cdy = dy - cy
    o1 = abx * (cy - ay) - aby * (cx - ax)
    o2 = abx * (dy - ay) - aby * (dx - ax)
    o3 = cdx * (ay - cy) - cdy * (ax - cx)
    o4 = cdx * (by - cy) - cdy * (bx - cx)
    # A proper crossing: each segment has the other's ends strictly on opposite sides. Signs
    # within rounding noise of zero (nearly collinear segments) are not trusted; the
    # endpoint distances below are then exact to that noise.
    noise = 1e-12 * (abx * abx + aby * aby + cdx * cdx + cdy * cdy + (cx - ax) ** 2 + (cy - ay) ** 2)
    if o1 * o2 < 0.0 and o3 * o4 < 0.0 and min(min(abs(o1), abs(o2)), min(abs(o3), abs(o4))) > noise:
        return 0.0
    return min(
        min(point_segment_distance(ax, ay, cx, cy, dx, dy), point_segment_distance(bx, by, cx, cy, dx, dy)),
        min(point_segment_distance(cx, cy, ax, ay, bx, by), point_segment_distance(dx, dy, ax, ay, bx, by)),
    )


@kernel
def _corners_to_rectangle_distance2(xa, ya, ca, sa, hla, hda, xb, yb, cb, sb, hlb, hdb):
    """Smallest squared distance from a corner of rectangle A to the filled rectangle B."""
    best = np.inf
    for k in range(4):
        su = 1.0 if k < 2 else -1.0
        sv = 1.0 if k % 2 == 0 else -1.0
        px = xa + su * hla * ca - sv * hda * sa - xb
        py = ya + su * hla * sa + sv * hda * ca - yb
        du = max(abs(px * cb + py * sb) - hlb, 0.0)
        dv = max(abs(py * cb - px * sb) - hdb, 0.0)
        best = min(best, du * du + dv * dv)
    return best


@kernel(inline="always")
def _edge_normals(c1, s1, hl1, hd1, c2, s2, hl2, hd2):
    """The four edge normals of two rectangles (angle cosines and sines, half lengths and half
    widths), each as (ux, uy, reach): the unit normal and the sum of the two rectangles'
    projected half widths on it."""
    cos_rel = abs(c1 * c2 + s1 * s2)
    sin_rel = abs(c1 * s2 - s1 * c2)
    return (
        (c1, s1, hl1 + cos_rel * hl2 + sin_rel * hd2),
        (-s1, c1, hd1 + sin_rel * hl2 + cos_rel * hd2),
        (c2, s2, hl2 + cos_rel * hl1 + sin_rel * hd1),
        (-s2, c2, hd2 + sin_rel * hl1 + cos_rel * hd1),
    )


@inner_kernel
def _separating_axis(x1, y1, c1, s1, hl1, hd1, x2, y2, c2, s2, hl2, hd2):
    """Best separating axis of two rectangles.

    Returns
    -------
    (float, float, float)
        The margin: the largest, over the four edge normals, of (distance between the projected
        centres) - (sum of projected half widths), positive when separated, zero touching and
        negative overlapping; and the unit normal (nx, ny) of that axis, pointing from
        rectangle 1 towards rectangle 2.
    """
    dx = x2 - x1
    dy = y2 - y1
    best, nx, ny = -np.inf, 0.0, 0.0
    for ux, uy, reach in _edge_normals(c1, s1, hl1, hd1, c2, s2, hl2, hd2):
        along = dx * ux + dy * uy
        margin = abs(along) - reach
        if margin > best:
            sign = 1.0 if along >= 0.0 else -1.0
            best, nx, ny = margin, sign * ux, sign * uy
    return best, nx, ny


@kernel
def _rectangle_separation(x1, y1, c1, s1, hl1, hd1, x2, y2, c2, s2, hl2, hd2):
    """Separating-axis margin of two rectangles: the margin of :func:`_separating_axis` (the same
    number), without its axis, as a maximum rather than a search."""
    dx = x2 - x1
    dy = y2 - y1
    a, b, c, d = _edge_normals(c1, s1, hl1, hd1, c2, s2, hl2, hd2)
    return max(
        abs(dx * a[0] + dy * a[1]) - a[2],
        abs(dx * b[0] + dy * b[1]) - b[2],
        abs(dx * c[0] + dy * c[1]) - c[2],
        abs(dx * d[0] + dy * d[1]) - d[2],
    )


@kernel
def _rectangle_gap_given_margin(margin, x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2):
    """Exact gap of two rectangles whose separating-axis margin is ``margin`` (0.0 unless > 0)."""
    if margin <= 0.0:
        return 0.0
    hl1 = 0.5 * length1
    hd1 = 0.5 * diameter1
    hl2 = 0.5 * length2
    hd2 = 0.5 * diameter2
    d2 = min(
        _corners_to_rectangle_distance2(x1, y1, c1, s1, hl1, hd1, x2, y2, c2, s2, hl2, hd2),
        _corners_to_rectangle_distance2(x2, y2, c2, s2, hl2, hd2, x1, y1, c1, s1, hl1, hd1),
    )
    return np.sqrt(d2)


# --------------------------------------------------------------------------- public kernels


@kernel
def gap_lower_bound_cs(x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2):
    """A cheap lower bound on the gap of two rods of either shape, with its direction.

    The separating-axis margin of the two ``length`` x ``diameter`` rectangles, which enclose
    the rods of either shape (a projection never exceeds the distance; negative when they may
    touch), and the unit normal (nx, ny) of that axis pointing from rod 1 towards rod 2: while
    the margin is positive, the rods are at least that far apart along (nx, ny).

    Returns
    -------
    (float, float, float)
    """
    return _separating_axis(
        x1, y1, c1, s1, 0.5 * length1, 0.5 * diameter1, x2, y2, c2, s2, 0.5 * length2, 0.5 * diameter2
    )


@kernel
def gap_margin_cs(x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2):
    """The margin of :func:`gap_lower_bound_cs` alone (the same number, found more cheaply)."""
    return _rectangle_separation(
        x1, y1, c1, s1, 0.5 * length1, 0.5 * diameter1, x2, y2, c2, s2, 0.5 * length2, 0.5 * diameter2
    )


@kernel
def rod_gap_cs(x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2, shape):
    """:func:`rod_gap` with each angle given by its cosine and sine (the simulator keeps those)."""
    if shape == RECTANGLE:
        margin = _rectangle_separation(
            x1, y1, c1, s1, 0.5 * length1, 0.5 * diameter1, x2, y2, c2, s2, 0.5 * length2, 0.5 * diameter2
        )
        return _rectangle_gap_given_margin(
            margin, x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2
        )
    return max(_axis_distance_cs(x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2, shape)
               - 0.5 * (diameter1 + diameter2), 0.0)


@kernel
def rod_gap_given_bound_cs(margin, x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2, shape):
    """:func:`rod_gap_cs` when ``margin``, what :func:`gap_lower_bound_cs` gives for these rods,
    is known already (rectangles then skip working it out again; the answer is the same)."""
    if shape == RECTANGLE:
        return _rectangle_gap_given_margin(
            margin, x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2
        )
    return rod_gap_cs(x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2, shape)


@kernel
def rod_separation_cs(x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2, shape):
    """A signed separation of two rods (angles given by cosine and sine): negative exactly when
    they overlap (:func:`rods_overlap_cs` tests its sign).

    Rectangles: their separating-axis margin; spherocylinders: the distance between their axis
    segments less the mean diameter. Either changes by at most a few times the distance the
    points of a rod move (D), so a pose known to that accuracy decides the sign of a separation
    much farther from zero.
    """
    if shape == RECTANGLE:
        return _rectangle_separation(
            x1, y1, c1, s1, 0.5 * length1, 0.5 * diameter1, x2, y2, c2, s2, 0.5 * length2, 0.5 * diameter2
        )
    axes = _axis_distance_cs(x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2, shape)
    return axes - 0.5 * (diameter1 + diameter2)


@kernel
def rods_overlap_cs(x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2, shape):
    """:func:`rods_overlap` with each angle given by its cosine and sine."""
    return rod_separation_cs(x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2, shape) < 0.0


@inner_kernel
def _axis_distance_cs(x1, y1, c1, s1, length1, diameter1, x2, y2, c2, s2, length2, diameter2, shape):
    """Distance between the axis segments that two spherocylinders are built on."""
    h1 = axis_half_length(length1, diameter1, shape)
    h2 = axis_half_length(length2, diameter2, shape)
    return segment_distance(
        x1 - c1 * h1, y1 - s1 * h1, x1 + c1 * h1, y1 + s1 * h1,
        x2 - c2 * h2, y2 - s2 * h2, x2 + c2 * h2, y2 + s2 * h2,
    )


@kernel
def rod_gap(x1, y1, theta1, length1, diameter1, x2, y2, theta2, length2, diameter2, shape):
    """Exact closest distance between two rods, 0.0 when they touch or overlap.

    Parameters
    ----------
    x1, y1, theta1, length1, diameter1 : float
        First rod: centre (D), angle (radians), length tip to tip (D), diameter (D).
    x2, y2, theta2, length2, diameter2 : float
        Second rod, likewise.
    shape : int
        Shape code from :data:`SHAPES` (both rods have the same shape).

    Returns
    -------
    float
        The gap in D.
    """
    return rod_gap_cs(
        x1, y1, np.cos(theta1), np.sin(theta1), length1, diameter1,
        x2, y2, np.cos(theta2), np.sin(theta2), length2, diameter2, shape,
    )


@kernel
def rods_overlap(x1, y1, theta1, length1, diameter1, x2, y2, theta2, length2, diameter2, shape):
    """True when two rods strictly overlap (share interior); touching is not overlap.

    Arguments as for :func:`rod_gap`.
    """
    return rods_overlap_cs(
        x1, y1, np.cos(theta1), np.sin(theta1), length1, diameter1,
        x2, y2, np.cos(theta2), np.sin(theta2), length2, diameter2, shape,
    )


@kernel
def rod_gaps(x, y, theta, length, diameter, shape, pairs):
    """Gaps of many rod pairs at once.

    Parameters
    ----------
    x, y, theta, length, diameter : ndarray
        Per-rod values (D; ``theta`` in radians).
    shape : int
        Shape code from :data:`SHAPES`.
    pairs : ndarray of int, shape (M, 2)
        Indices of the two rods of each pair.

    Returns
    -------
    ndarray, shape (M,)
        ``rod_gap`` of each pair.
    """
    gaps = np.empty(pairs.shape[0])
    for k in range(pairs.shape[0]):
        i = pairs[k, 0]
        j = pairs[k, 1]
        gaps[k] = rod_gap(
            x[i], y[i], theta[i], length[i], diameter[i], x[j], y[j], theta[j], length[j], diameter[j], shape
        )
    return gaps


@kernel
def box_clearance(x, y, theta, length, diameter, shape, box_width, periodic):
    """Distance from a rod to the floor and, unless ``periodic``, the side walls.

    Negative when the rod crosses the floor or a wall. The walls stand at ``x = 0`` and
    ``x = box_width``; with periodic sides only the floor counts.
    """
    hx, hy = half_extents(theta, length, diameter, shape)
    return box_clearance_extents(x, y, hx, hy, box_width, periodic)


@kernel
def box_clearance_extents(x, y, hx, hy, box_width, periodic):
    """:func:`box_clearance` of a rod given by its centre and bounding-box half extents."""
    clearance = y - hy
    if not periodic:
        clearance = min(clearance, min(x - hx, box_width - x - hx))
    return clearance
