"""Rod-table columns as arrays, and rod outlines as shapely polygons.

Every measure starts here, so that all of them read a rod table the same way: centres
``x``, ``y`` in rod diameters D (y up, floor at y = 0, left wall at x = 0), ``angle_deg`` in
(-90, 90] counter-clockwise from horizontal, ``length`` tip to tip and ``diameter`` in D.
"""

from dataclasses import dataclass

import numpy as np
import shapely

from rodsim.errors import InputError
from rodsim.geometry import half_extents_of_all, shape_code
from rodsim.rodtable import validate_rod_table

REPEATED_VERTEX_D = 1e-12
"""Distance (D) within which an outline's vertex repeats the one before it and is left out."""


@dataclass(frozen=True)
class RodArrays:
    """The columns of a rod table as float arrays (D and radians)."""

    x: np.ndarray
    y: np.ndarray
    theta_rad: np.ndarray
    length: np.ndarray
    diameter: np.ndarray

    @property
    def n(self):
        """Number of rods."""
        return self.x.size

    @property
    def mean_length(self):
        """Mean rod length L, in D (the length unit of the ``_L`` measures)."""
        return float(self.length.mean())


def rod_arrays(table, source="rod table"):
    """Validate a rod table and return its columns as :class:`RodArrays` (which are returned as
    they are).

    Raises
    ------
    InputError
        The table breaks the rod-table contract or has no rows.
    """
    if isinstance(table, RodArrays):
        return table
    table = validate_rod_table(table, source=source)
    if table.empty:
        raise InputError(f"{source}: rod table has no rows")
    return RodArrays(
        x=table["x"].to_numpy(float),
        y=table["y"].to_numpy(float),
        theta_rad=np.deg2rad(table["angle_deg"].to_numpy(float)),
        length=table["length"].to_numpy(float),
        diameter=table["diameter"].to_numpy(float),
    )


def check_gap_tolerance(gap_tol_d):
    """Return a gap tolerance (D) if it is a non-negative number, else raise :class:`InputError`."""
    if gap_tol_d is None or not np.isfinite(gap_tol_d) or gap_tol_d < 0:
        raise InputError(f"gap_tol_d: must be a non-negative number of D, got {gap_tol_d!r}")
    return float(gap_tol_d)


def rod_polygons(rods, shape="rectangle", grow_d=0.0, quad_segs=4):
    """Outlines of the rods as shapely polygons, each grown by ``grow_d`` (D) on every side.

    Parameters
    ----------
    rods : RodArrays
    shape : {"rectangle", "spherocylinder"}
        A rectangle ``length`` x ``diameter``, or a stadium of that tip-to-tip length.
    grow_d : float
        Outward growth (a Minkowski sum with a disc of this radius), in D.
    quad_segs : int
        Segments per quarter circle for the round parts.

    Returns
    -------
    numpy.ndarray of shapely.Polygon
    """
    cores, radii = _outline_cores(rods, shape, grow_d)
    if radii is None:
        return cores
    return shapely.buffer(cores, radii, quad_segs=quad_segs)


def outline_vertices(rods, shape="rectangle", grow_d=0.0, quad_segs=4):
    """The vertices of :func:`rod_polygons` (same arguments), computed directly, anticlockwise.

    Every outline is a few arcs about points fixed in the rod: a grown rectangle a quarter
    circle of ``quad_segs`` segments about each corner (just the corners when ``grow_d`` is 0),
    a spherocylinder a half circle of ``2 * quad_segs`` segments about each end of its axis (a
    disc, whose axis has no length, a circle of ``4 * quad_segs``); the polygons GEOS draws for
    those buffers, to rounding.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray)
        ``x``, ``y`` of all vertices (rod k's at ``start[k]:start[k + 1]``, not closed) and
        ``start``.
    """
    shape_code(shape)
    half_l, half_d = 0.5 * rods.length, 0.5 * rods.diameter
    if shape == "spherocylinder":
        along = np.stack([half_l - half_d, half_d - half_l], axis=1)  # the right end's cap first
        across = np.zeros_like(along)
        first_turn, sweep, n_segments, radius = np.array([-0.5, 0.5]) * np.pi, np.pi, 2 * quad_segs, half_d + grow_d
        theta = np.where(along[:, 0] > 0.0, rods.theta_rad, 0.0)  # a disc: not turned, as GEOS buffers a point
    else:  # the corners from the lower right, anticlockwise
        along = np.stack([half_l, half_l, -half_l, -half_l], axis=1)
        across = np.stack([-half_d, half_d, half_d, -half_d], axis=1)
        first_turn, sweep = np.array([-0.5, 0.0, 0.5, 1.0]) * np.pi, 0.5 * np.pi
        n_segments, radius = (quad_segs, np.full(rods.n, float(grow_d))) if grow_d > 0 else (0, np.zeros(rods.n))
        theta = rods.theta_rad
    turn = first_turn[:, None] + np.arange(n_segments + 1) * (sweep / max(n_segments, 1))  # (arc, point)
    cos_t, sin_t = np.cos(theta)[:, None], np.sin(theta)[:, None]
    centre_x = rods.x[:, None] + along * cos_t - across * sin_t
    centre_y = rods.y[:, None] + along * sin_t + across * cos_t
    angle = theta[:, None, None] + turn[None, :, :]
    x = (centre_x[:, :, None] + radius[:, None, None] * np.cos(angle)).reshape(rods.n, -1)
    y = (centre_y[:, :, None] + radius[:, None, None] * np.sin(angle)).reshape(rods.n, -1)
    # a disc's two caps share their centre, so each cap's last point is the next one's first
    kept = np.hypot(x - np.roll(x, 1, axis=1), y - np.roll(y, 1, axis=1)) > REPEATED_VERTEX_D
    return x[kept], y[kept], np.concatenate([[0], np.cumsum(kept.sum(axis=1))]).astype(np.int64)


def union_of_rods(rods, shape="rectangle", grow_d=0.0, quad_segs=4):
    """The union of :func:`rod_polygons` (same arguments), as one shapely geometry.

    Each grown outline is a buffer of a core (a rectangle, or a stadium's axis); the cores that
    share a buffer distance are buffered together, as one collection, which gives the union of
    their buffers in one noding pass, several times faster than a union of the grown outlines
    and the same polygon to rounding (the same offset curves are merged).
    """
    cores, radii = _outline_cores(rods, shape, grow_d)
    if radii is None:
        return shapely.union_all(cores)
    radii = np.broadcast_to(radii, cores.shape)
    groups = [shapely.buffer(shapely.geometrycollections(cores[radii == radius]), radius, quad_segs=quad_segs)
              for radius in np.unique(radii)]
    return groups[0] if len(groups) == 1 else shapely.union_all(groups)


def _outline_cores(rods, shape, grow_d):
    """The cores of the rod outlines and their buffer distances (None: the cores are the outlines).

    A spherocylinder is its axis buffered by half its diameter plus ``grow_d``; a rectangle is
    itself, buffered by ``grow_d`` when that is positive.
    """
    shape_code(shape)
    cos_t, sin_t = np.cos(rods.theta_rad), np.sin(rods.theta_rad)
    if shape == "spherocylinder":
        half_axis = 0.5 * (rods.length - rods.diameter)
        ends = np.stack(
            [
                np.stack([rods.x - half_axis * cos_t, rods.y - half_axis * sin_t], axis=1),
                np.stack([rods.x + half_axis * cos_t, rods.y + half_axis * sin_t], axis=1),
            ],
            axis=1,
        )
        return shapely.linestrings(ends), 0.5 * rods.diameter + grow_d
    half_l, half_d = 0.5 * rods.length, 0.5 * rods.diameter
    corner_signs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float)
    along = corner_signs[None, :, 0] * half_l[:, None]
    across = corner_signs[None, :, 1] * half_d[:, None]
    corners_x = rods.x[:, None] + along * cos_t[:, None] - across * sin_t[:, None]
    corners_y = rods.y[:, None] + along * sin_t[:, None] + across * cos_t[:, None]
    return shapely.polygons(np.stack([corners_x, corners_y], axis=2)), (grow_d if grow_d > 0 else None)


def rod_extents(rods, shape="rectangle"):
    """Axis-aligned bounds of each rod: ``(x_min, x_max, y_min, y_max)`` arrays, in D."""
    half_x, half_y = half_extents_of_all(rods.theta_rad, rods.length, rods.diameter, shape_code(shape))
    return rods.x - half_x, rods.x + half_x, rods.y - half_y, rods.y + half_y
