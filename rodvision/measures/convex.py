"""Intersections of convex polygons, pair by pair (Sutherland-Hodgman clipping in numba).

The packing fraction (:mod:`rodvision.measures.density`) needs the overlaps of every pair of
overlapping rods, thousands of intersections of a rectangle with a rectangle; clipping one by
the other's edges is exact for convex polygons and, for such small ones, far cheaper than a
general polygon intersection (GEOS) called once a pair.
"""

import numpy as np
import shapely

from rodsim.jit import inner_kernel, kernel


def convex_intersections(first, second):
    """The intersection of each pair of convex polygons ``first[k]`` and ``second[k]``.

    Parameters
    ----------
    first, second : numpy.ndarray of shapely.Polygon
        Convex polygons without holes, in either orientation, of the same length.

    Returns
    -------
    (numpy.ndarray of shapely.Polygon, numpy.ndarray of bool)
        The intersections of positive area, and for each pair whether its intersection has a
        positive area (is among them).
    """
    first_x, first_y, first_start = vertex_arrays(first)
    second_x, second_y, second_start = vertex_arrays(second)
    x, y, start, area = _clipped(first_x, first_y, first_start, second_x, second_y, second_start)
    count = np.diff(start)
    positive = (area > 0.0) & (count >= 3)
    keep = np.repeat(positive, count)
    ring_index = np.repeat(np.arange(positive.sum()), count[positive])
    rings = shapely.linearrings(np.column_stack([x[keep], y[keep]]), indices=ring_index) if keep.any() else np.empty(0, dtype=object)
    return shapely.polygons(rings), positive


def vertex_arrays(polygons):
    """The polygons' vertices, concatenated without the closing ones: (x, y, start) with polygon
    k at ``start[k]:start[k + 1]``."""
    rings = shapely.get_exterior_ring(polygons)
    counts = shapely.get_num_coordinates(rings) - 1
    coords = shapely.get_coordinates(rings)
    keep = np.ones(len(coords), dtype=bool)
    keep[np.cumsum(counts + 1) - 1] = False
    return coords[keep, 0].copy(), coords[keep, 1].copy(), np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)


@inner_kernel
def signed_area(x, y, lo, hi):
    """The signed area of the polygon of vertices ``lo:hi`` of ``x, y`` (positive when it
    runs anticlockwise)."""
    area = 0.0
    for v in range(lo, hi):
        w = v + 1 if v + 1 < hi else lo
        area += x[v] * y[w] - x[w] * y[v]
    return 0.5 * area


@kernel
def _clipped(first_x, first_y, first_start, second_x, second_y, second_start):
    """Each first polygon clipped by the edges of its second one (Sutherland-Hodgman, the
    clipping by each edge written out here: a kernel of its own costs its compiling); returns
    the vertices (concatenated: x, y, start) and the area of each result."""
    n_pairs = first_start.size - 1
    capacity = 0
    for k in range(n_pairs):
        capacity += (first_start[k + 1] - first_start[k]) + (second_start[k + 1] - second_start[k])
    x, y = np.empty(capacity), np.empty(capacity)
    start = np.empty(n_pairs + 1, np.int64)  # and fills: np.zeros compiles two functions more
    start[:] = 0
    area = np.empty(n_pairs)
    area[:] = 0
    size = np.int64(0)  # not the literal 0, for which numba would compile signed_area once more
    for k in range(n_pairs):
        lo, hi = first_start[k], first_start[k + 1]
        clip_lo, clip_hi = second_start[k], second_start[k + 1]
        room = (hi - lo) + (clip_hi - clip_lo)
        px, py = np.empty(room), np.empty(room)
        qx, qy = np.empty(room), np.empty(room)
        n = hi - lo
        for v in range(n):  # loops, not slice assignments: cheaper to compile
            px[v], py[v] = first_x[lo + v], first_y[lo + v]
        sign = 1.0 if signed_area(second_x, second_y, clip_lo, clip_hi) > 0.0 else -1.0
        for v in range(clip_lo, clip_hi):
            if n == 0:
                break
            w = v + 1 if v + 1 < clip_hi else clip_lo
            # Clip px[:n], py[:n] to the side of the line v -> w that `sign` gives (+1: the
            # left) into qx, qy.
            ax, ay, bx, by = second_x[v], second_y[v], second_x[w], second_y[w]
            m = 0
            for i in range(n):
                j = i - 1 if i > 0 else n - 1  # the edge from vertex j to vertex i
                side_j = sign * ((bx - ax) * (py[j] - ay) - (by - ay) * (px[j] - ax))
                side_i = sign * ((bx - ax) * (py[i] - ay) - (by - ay) * (px[i] - ax))
                if (side_i >= 0.0) != (side_j >= 0.0):
                    t = side_j / (side_j - side_i)
                    qx[m], qy[m] = px[j] + t * (px[i] - px[j]), py[j] + t * (py[i] - py[j])
                    m += 1
                if side_i >= 0.0:
                    qx[m], qy[m] = px[i], py[i]
                    m += 1
            n = m
            px, qx, py, qy = qx, px, qy, py
        for v in range(n):
            x[size + v], y[size + v] = px[v], py[v]
        area[k] = abs(signed_area(x, y, size, size + n)) if n >= 3 else 0.0
        size += n
        start[k + 1] = size
    return x[:size], y[:size], start, area
