"""The boundary of a union of convex polygons, traced through the arrangement of their edges.

For the voids of a rod table (:func:`rodvision.measures.voids.voids_from_table`) the union of
a few thousand grown rod outlines is needed only for its rings. Each outline is convex, so the
boundary of the union is made of the pieces of the outlines' edges that lie inside no other
outline, joined where two edges cross: split every edge where it crosses an edge of another
outline, drop the pieces that another outline covers (counted at each outline's first vertex,
then one up or down at each crossing along its boundary), and follow what is left (a piece that
ends on a crossing goes on along the other edge there). That is several times faster than a
general polygon union (GEOS), which must also handle shapes that are not convex, and it gives
the same rings to rounding (the crossings are the same points).

Only the generic case is handled: when an edge is shorter than :data:`TOLERANCE_D` (a repeated
vertex), two edges touch or run along each other, or an outline's first vertex lies on another
outline's edge, within :data:`TOLERANCE_D` (or the
count of covering outlines comes out inconsistent), :func:`union_rings` returns None and the
caller takes the general union instead.
"""

import numpy as np
import shapely

from rodsim.jit import inner_kernel, kernel

TOLERANCE_D = 1e-9
"""Distance (D) within which a vertex, a crossing or a midpoint counts as on another edge."""


def union_rings(x, y, start):
    """The rings of the boundary of the union of convex polygons.

    Parameters
    ----------
    x, y, start : numpy.ndarray
        The polygons' vertices, concatenated (polygon k at ``start[k]:start[k + 1]``, not
        closed), each polygon convex, in either orientation (as from
        :func:`rodvision.measures.convex.vertex_arrays`).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray) or None
        The rings' vertices (k, 2), the ring of each vertex (k,) and each ring's signed area
        (positive: a shell, anticlockwise; negative: a hole, clockwise). None when the
        arrangement is not generic (see the module docstring).
    """
    x, y, start = np.array(x, dtype=float), np.array(y, dtype=float), np.asarray(start, dtype=np.int64)
    first_vertex = start[:-1]
    boxes = shapely.box(np.minimum.reduceat(x, first_vertex), np.minimum.reduceat(y, first_vertex),
                        np.maximum.reduceat(x, first_vertex), np.maximum.reduceat(y, first_vertex))
    first, second = shapely.STRtree(boxes).query(boxes)
    later = first < second
    pairs = np.column_stack([first[later], second[later]]).astype(np.int64)
    geometry = _edge_geometry(x, y, start)  # turns the polygons anticlockwise first
    if geometry[1].size and geometry[1].min() <= TOLERANCE_D:
        return None  # an edge of no length has no line to measure sides from
    crossings = _crossings(x, y, start, geometry, pairs, TOLERANCE_D)
    if not crossings[-1]:
        return None
    split_edge = crossings[0].ravel()
    order = np.lexsort((crossings[1].ravel(), split_edge))  # by edge, then along it
    first_split = np.searchsorted(split_edge[order], np.arange(x.size + 1))
    offsets, neighbours = _neighbour_lists(start.size - 1, pairs)
    rings, generic = _boundary_rings(x, y, start, geometry, offsets, neighbours, crossings, order, first_split,
                                     TOLERANCE_D)
    return rings if generic else None


def _edge_geometry(x, y, start):
    """The polygons' vertices (concatenated, polygon p at ``start[p]:start[p + 1]``) turned in
    place to run anticlockwise; then per edge (vertex v to the next vertex of its polygon): its
    end vertex, length and bounding box; per polygon its bounding box (rows x_min, x_max,
    y_min, y_max). Array arithmetic, not a kernel (which costs its compiling)."""
    first, size = start[:-1], np.diff(start)
    polygon = np.repeat(np.arange(size.size), size)
    rank = np.arange(x.size) - first[polygon]  # of each vertex in its polygon
    end = np.where(rank + 1 < size[polygon], np.arange(x.size) + 1, first[polygon])
    twice_area = np.add.reduceat(x * y[end] - x[end] * y, first) if x.size else np.zeros(0)
    turned = np.where((twice_area < 0.0)[polygon], first[polygon] + size[polygon] - 1 - rank, np.arange(x.size))
    x[:], y[:] = x[turned], y[turned]
    length = np.hypot(x[end] - x, y[end] - y)
    edge_box = np.stack([np.minimum(x, x[end]), np.maximum(x, x[end]), np.minimum(y, y[end]), np.maximum(y, y[end])])
    if x.size == 0:
        return end, length, edge_box, np.empty((4, size.size))
    polygon_box = np.stack([np.minimum.reduceat(x, first), np.maximum.reduceat(x, first),
                            np.minimum.reduceat(y, first), np.maximum.reduceat(y, first)])
    return end, length, edge_box, polygon_box


@inner_kernel
def _boxes_meet(box, i, other, j, tol):
    """Whether box column i of ``box`` and column j of ``other`` overlap, or come within ``tol``."""
    return not (box[1, i] < other[0, j] - tol or other[1, j] < box[0, i] - tol
                or box[3, i] < other[2, j] - tol or other[3, j] < box[2, i] - tol)


@inner_kernel
def _side(x, y, end, length, v, px, py):
    """Signed distance of (px, py) from the line of edge v (positive on the left)."""
    w = end[v]
    return ((x[w] - x[v]) * (py - y[v]) - (y[w] - y[v]) * (px - x[v])) / length[v]


@inner_kernel
def _edges_near(start, edge_box, polygon_box, polygon, other, tol, near):
    """The edges of ``polygon`` whose boxes meet the box of ``other``: written into ``near``,
    their count returned."""
    n = 0
    for v in range(start[polygon], start[polygon + 1]):
        if _boxes_meet(edge_box, v, polygon_box, other, tol):
            near[n] = v
            n += 1
    return n


@kernel
def _crossings(x, y, start, geometry, pairs, tol):
    """Every crossing of an edge of one polygon of a pair with an edge of the other.

    Returns
    -------
    (edges, params, entering, points, ok)
        ``edges`` (c, 2): the two edges of each crossing, ``params`` (c, 2): where along each
        (0 to 1), ``entering`` (c, 2): whether each edge enters the other's polygon there,
        ``points`` (c, 2): the crossing; ``ok`` False when two edges touch or run within
        ``tol`` of each other.
    """
    end, length, edge_box, polygon_box = geometry
    capacity = 0
    for k in range(pairs.shape[0]):
        a, b = pairs[k, 0], pairs[k, 1]
        capacity += (start[a + 1] - start[a]) + (start[b + 1] - start[b])
    edges = np.empty((capacity, 2), dtype=np.int64)
    params = np.empty((capacity, 2))
    entering = np.empty((capacity, 2), dtype=np.bool_)
    points = np.empty((capacity, 2))
    most = 0
    for p in range(start.size - 1):
        most = max(most, start[p + 1] - start[p])
    near_a, near_b = np.empty(most, dtype=np.int64), np.empty(most, dtype=np.int64)
    n = 0
    for k in range(pairs.shape[0]):
        a, b = pairs[k, 0], pairs[k, 1]
        n_b = _edges_near(start, edge_box, polygon_box, b, a, tol, near_b)
        if n_b == 0:
            continue
        for e in near_a[: _edges_near(start, edge_box, polygon_box, a, b, tol, near_a)]:
            for f in near_b[:n_b]:
                if not _boxes_meet(edge_box, e, edge_box, f, tol):
                    continue
                d1 = _side(x, y, end, length, f, x[e], y[e])
                d2 = _side(x, y, end, length, f, x[end[e]], y[end[e]])
                if (d1 > tol and d2 > tol) or (d1 < -tol and d2 < -tol):
                    continue
                d3 = _side(x, y, end, length, e, x[f], y[f])
                d4 = _side(x, y, end, length, e, x[end[f]], y[end[f]])
                if (d3 > tol and d4 > tol) or (d3 < -tol and d4 < -tol):
                    continue
                if min(abs(d1), abs(d2), abs(d3), abs(d4)) <= tol or n == capacity:
                    return edges[:0], params[:0], entering[:0], points[:0], False
                t = d1 / (d1 - d2)
                edges[n, 0], edges[n, 1] = e, f
                params[n, 0], params[n, 1] = t, d3 / (d3 - d4)
                entering[n, 0], entering[n, 1] = d1 < 0.0, d3 < 0.0  # from outside the edge's line
                points[n, 0], points[n, 1] = x[e] + t * (x[end[e]] - x[e]), y[e] + t * (y[end[e]] - y[e])
                n += 1
    return edges[:n], params[:n], entering[:n], points[:n], True


@inner_kernel
def _covered(px, py, polygon, x, y, start, geometry, tol):
    """1 if the point lies inside the anticlockwise convex polygon, 0 if outside, -1 if
    within ``tol`` of its boundary."""
    end, length, _, polygon_box = geometry
    if not (polygon_box[0, polygon] - tol <= px <= polygon_box[1, polygon] + tol
            and polygon_box[2, polygon] - tol <= py <= polygon_box[3, polygon] + tol):
        return 0
    near = False
    for v in range(start[polygon], start[polygon + 1]):
        distance = _side(x, y, end, length, v, px, py)
        if distance < -tol:
            return 0
        if distance <= tol:
            near = True
    return -1 if near else 1


def _neighbour_lists(n_polygons, pairs):
    """The other polygon of every pair, per polygon, each polygon's in the order of the pairs:
    (offsets, neighbours) in CSR form."""
    order = np.argsort(pairs.ravel(), kind="stable")
    offsets = np.concatenate([[0], np.cumsum(np.bincount(pairs.ravel(), minlength=n_polygons))])
    return offsets, pairs[:, ::-1].ravel()[order]


@kernel
def _boundary_rings(x, y, start, geometry, offsets, neighbours, crossings, order, first_split, tol):
    """The rings of the union's boundary, for :func:`union_rings`: the edges cut at their
    crossings into pieces, the pieces on the boundary, and the rings followed through them
    (one kernel, not two: each costs its compiling).

    ``offsets``, ``neighbours``: the polygons each polygon pairs with (:func:`_neighbour_lists`);
    ``crossings`` is what :func:`_crossings` found; ``order`` the ends of the crossings
    (``crossings[0].ravel()``) by edge, then along it; ``first_split`` where each edge's run
    starts in ``order``. Edge e holds pieces ``first_split[e] + e`` to ``first_split[e + 1] + e``,
    in order along it. How many other polygons cover a piece is counted at each polygon's first
    vertex and carried round the polygon, one up or down at each crossing (the polygons are
    convex: an edge crosses into or out of the other polygon there); a piece covered by none is
    on the boundary. From each piece on the boundary the ring goes on with the next piece along
    the same polygon, or at a crossing along the other edge there.

    Returns
    -------
    ((vertices, ring_index, areas), generic)
        As :func:`union_rings` returns them, and whether the arrangement is generic (if not,
        the rings are empty).
    """
    n_polygons, n_edges = start.size - 1, x.size
    edges, _, entering, points, ok = crossings
    split_edge, crossing_entering = edges.ravel(), entering.ravel()
    position = np.empty(order.size, dtype=np.int64)  # where each end of a crossing sits in `order`
    for rank in range(order.size):
        position[order[rank]] = rank
    n_pieces = n_edges + order.size
    start_x, start_y = np.empty(n_pieces), np.empty(n_pieces)
    next_piece = np.empty(n_pieces, dtype=np.int64)
    on_boundary = np.empty(n_pieces, dtype=np.bool_)
    for p in range(n_polygons):
        if not ok:
            break
        cover = 0
        for k in range(offsets[p], offsets[p + 1]):
            inside = _covered(x[start[p]], y[start[p]], neighbours[k], x, y, start, geometry, tol)
            ok &= inside >= 0
            cover += max(inside, 0)
        first_cover = cover
        for e in range(start[p], start[p + 1]):
            for s in range(first_split[e], first_split[e + 1] + 1):
                piece = s + e
                if s == first_split[e]:
                    start_x[piece], start_y[piece] = x[e], y[e]
                else:
                    start_x[piece], start_y[piece] = points[order[s - 1] // 2, 0], points[order[s - 1] // 2, 1]
                on_boundary[piece] = cover == 0
                if s == first_split[e + 1]:
                    next_piece[piece] = first_split[geometry[0][e]] + geometry[0][e]
                else:  # it ends on the crossing `order[s]`: go on along the other edge there
                    other = position[order[s] ^ 1]
                    next_piece[piece] = other + split_edge[order[other]] + 1
                    cover += 1 if crossing_entering[order[s]] else -1
                    ok &= cover >= 0
        ok &= cover == first_cover
    no_rings = np.empty((0, 2)), np.empty(0, dtype=np.int64), np.empty(0)
    if not ok:
        return no_rings, False
    # The rings, followed through the pieces on the boundary.
    ring_of = np.empty(n_pieces, np.int64)
    ring_of[:] = -1
    vertices = np.empty((n_pieces, 2))
    ring_index = np.empty(n_pieces, dtype=np.int64)
    areas = np.empty(n_pieces)
    areas[:] = 0
    n_vertices, n_rings = 0, 0
    for piece in range(n_pieces):
        if not on_boundary[piece] or ring_of[piece] >= 0:
            continue
        current = piece
        while ring_of[current] < 0:
            following = next_piece[current]
            if not on_boundary[current] or np.hypot(start_x[following] - start_x[current], start_y[following] - start_y[current]) <= tol:
                return no_rings, False  # the boundary runs into a covered piece, or a piece is too short
            ring_of[current] = n_rings
            vertices[n_vertices, 0], vertices[n_vertices, 1] = start_x[current], start_y[current]
            ring_index[n_vertices] = n_rings
            areas[n_rings] += 0.5 * (start_x[current] * start_y[following] - start_x[following] * start_y[current])
            n_vertices += 1
            current = following
        if current != piece:
            return no_rings, False  # two pieces run into one
        n_rings += 1
    return (vertices[:n_vertices], ring_index[:n_vertices], areas[:n_rings]), True
