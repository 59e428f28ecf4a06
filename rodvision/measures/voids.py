"""Voids: connected empty regions enclosed by rods, from a rod table or from a photo.

One definition for both routes: the empty space is opened by a disc of radius g = gap_tol_d / 2
(a morphological opening), so a gap between rods narrower than the tolerance does not join two
voids, and a void is a connected part of that opened space which is not open to the free
surface, a wall or the edge of the picture. From a rod table the opening is exact at any alpha
(polygons): the holes of the union of the rods each grown by g, each hole grown back by g. From a
photo it is the same on a raster: the bright background eroded by a disc of radius g,
labelled, the labels that reach outside the pile mask dropped, and the rest dilated back; the
disc is at least wide enough to remove the rods' bright axial line, so on a photo the
tolerance is at least about half of D (see :func:`opening_radius_px`). The erosion and the
labelling run on a raster finer than the photo's pixels (:data:`SUBPIXELS`, grey levels
interpolated between pixel centres): on the photo's own grid the opened space between two rods
must be about a pixel wide to show at all, so a void whose opened space narrows to a thinner
neck would count as two.
"""

import cv2
import numpy as np
import pandas as pd
import shapely

from rodsim.errors import InputError
from rodsim.frame import ImageFrame
from rodvision.measures.arrangement import union_rings
from rodvision.measures.rods import check_gap_tolerance, outline_vertices, rod_arrays, union_of_rods

VOID_COLUMNS = ("area_d2", "area_L2", "x", "y")
_SLIVER_AREA_D2 = 1e-9  # holes this small are round-off of the polygon union, not voids
LINE_WIDTH_D = 1.0 / 3.0  # the bright axial line of a backlit rod covers the middle third
SUBPIXELS = 2  # fine grid cells per photo pixel (each axis) on which the photo route labels voids


def _void_table(area_d2, x, y, length_d):
    order = np.argsort(-np.asarray(area_d2), kind="stable")
    return pd.DataFrame(
        {
            "area_d2": np.asarray(area_d2, float)[order],
            "area_L2": np.asarray(area_d2, float)[order] / length_d**2,
            "x": np.asarray(x, float)[order],
            "y": np.asarray(y, float)[order],
        },
        columns=list(VOID_COLUMNS),
    )


def _enclosed_regions(holes, shells, material_points):
    """The holes of a union of polygons, less any part of the union that lies inside a hole.

    Parameters
    ----------
    holes : numpy.ndarray of shapely.Polygon
        The holes of the union's parts.
    shells, material_points : numpy.ndarray of shapely.Geometry
        Per part of the union: its outline without holes, and a point of it outside its own
        holes (a vertex of that outline will do: the rings of a union do not meet).
    """
    if holes.size == 0:
        return holes
    part_index, hole_index = shapely.STRtree(holes).query(material_points, predicate="within")
    for hole in np.unique(hole_index):
        holes[hole] = shapely.difference(holes[hole], shapely.union_all(shells[part_index[hole_index == hole]]))
    return holes[shapely.area(holes) > _SLIVER_AREA_D2]


def _union_holes(rods, shape, grow_d, quad_segs):
    """The enclosed regions (:func:`_enclosed_regions`) of the union of the rods grown by ``grow_d``.

    The union's rings come from the arrangement of the convex outlines' edges
    (:func:`rodvision.measures.arrangement.union_rings`), or, where that is not generic (edges
    that touch or run along each other), from the general union (:func:`union_of_rods`).
    """
    rings = union_rings(*outline_vertices(rods, shape, grow_d=grow_d, quad_segs=quad_segs))
    if rings is None:
        parts = shapely.get_parts(union_of_rods(rods, shape, grow_d=grow_d, quad_segs=quad_segs))
        interiors = [ring for part in parts for ring in part.interiors]
        holes = shapely.polygons(interiors) if interiors else np.empty(0, dtype=object)
        return _enclosed_regions(holes, shapely.polygons(shapely.get_exterior_ring(parts)), shapely.point_on_surface(parts))
    vertices, ring_index, signed_area = rings
    polygons = shapely.polygons(shapely.linearrings(vertices, indices=ring_index))
    first_vertex = np.searchsorted(ring_index, np.flatnonzero(signed_area > 0))
    return _enclosed_regions(polygons[signed_area < 0], polygons[signed_area > 0], shapely.points(vertices[first_vertex]))


def _grown_back(holes, grow_d, quad_segs):
    """The holes grown by ``grow_d``, each first written in one standard way: anticlockwise from
    its lowest left vertex.

    GEOS simplifies a buffer's input ring a little (vertices off line by under 1 % of the
    distance), in a way that depends on where the ring starts and which way it runs; without
    the standard form the grown area of a void (by up to about 1e-3 of it) would depend on how
    the union traced its hole.
    """
    return shapely.buffer(shapely.reverse(shapely.normalize(holes)), grow_d, quad_segs=quad_segs)


def voids_from_table(table, gap_tol_d, shape="rectangle", quad_segs=4):
    """The voids of a rod table, exactly (polygon geometry, no raster).

    Parameters
    ----------
    table : pandas.DataFrame or RodArrays
        A rod table (D).
    gap_tol_d : float
        Gap tolerance in D: a gap narrower than this between rods seals the space on either side.
    shape : {"rectangle", "spherocylinder"}
    quad_segs : int
        Segments per quarter circle of the round corners of the grown rods.

    Returns
    -------
    pandas.DataFrame
        One row a void, largest first: ``area_d2`` (D^2), ``area_L2`` (in L^2, L the mean rod
        length), ``x``, ``y`` (centroid, D).
    """
    check_gap_tolerance(gap_tol_d)
    rods = rod_arrays(table)
    grow = 0.5 * gap_tol_d
    holes = _union_holes(rods, shape, grow, quad_segs)
    voids = _grown_back(holes, grow, quad_segs) if grow > 0 else holes
    centroids = shapely.centroid(voids)
    return _void_table(shapely.area(voids), shapely.get_x(centroids), shapely.get_y(centroids), rods.mean_length)


def _grey_image(image, pile_mask):
    """The photo as one grey level per pixel, checked against the pile mask's shape."""
    image = np.asarray(image)
    if image.ndim == 3:
        image = image.mean(axis=2)
    if image.ndim != 2:
        raise InputError(f"image: expected a grey or colour picture, got shape {image.shape}")
    if pile_mask.shape != image.shape:
        raise InputError(f"pile_mask: shape {pile_mask.shape} differs from the image's {image.shape}")
    return image


def _otsu_threshold(grey, pile_mask):
    """Otsu's grey level between rods and background, over the pixels of the pile."""
    inside = grey[pile_mask]
    if inside.size == 0 or inside.min() == inside.max():
        raise InputError("image: the pile region is empty or uniform, no rods to separate")
    if inside.dtype == np.uint8:
        return cv2.threshold(inside.reshape(1, -1), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)[0]
    from skimage.filters import threshold_otsu

    return threshold_otsu(inside)


def background_mask(image, pile_mask, threshold=None):
    """Bright background pixels of a backlit photo (Otsu threshold over the pile mask by default).

    Parameters
    ----------
    image : numpy.ndarray
        Grey (H, W) or colour (H, W, 3) photo, any numeric type.
    pile_mask : numpy.ndarray of bool
        (H, W): pixels inside the pile region.
    threshold : float, optional
        Grey level above which a pixel is background, in the image's units.
    """
    grey = _grey_image(image, pile_mask)
    return grey > (_otsu_threshold(grey, pile_mask) if threshold is None else threshold)


def opening_radius_px(px_per_d, gap_tol_d, line_width_d=LINE_WIDTH_D):
    """Radius (pixels) of the disc that opens a photo's background in :func:`voids_from_image`.

    The larger of half the gap tolerance and what removes the rods' bright axial line: a line
    w pixels wide shows as a bright strip up to about w + 2 pixels wide once its edges are
    anti-aliased, so the radius is at least w / 2 + 1 pixels (a tolerance of 0.73 D at
    5 pixels per D, 0.53 D at 10). The tolerance the photo route applies is
    ``2 * radius / px_per_d`` D: give that to :func:`voids_from_table` to compare the routes.
    """
    check_gap_tolerance(gap_tol_d)
    if not np.isfinite(px_per_d) or px_per_d <= 0:
        raise InputError(f"px_per_d: must be a positive number, got {px_per_d!r}")
    if not np.isfinite(line_width_d) or line_width_d < 0:
        raise InputError(f"line_width_d: must be a non-negative number of D, got {line_width_d!r}")
    line_px = 0.5 * line_width_d * px_per_d + 1.0 if line_width_d > 0 else 0.0
    return max(0.5 * gap_tol_d * px_per_d, line_px)


def _fine_background(grey, pile_mask, threshold, subpixels):
    """Background (or outside the pile mask) on a grid ``subpixels`` times finer than the photo's.

    The grey levels are interpolated linearly before the threshold, so the anti-aliased edges
    of the rods place the background's edge between the photo's pixel centres. Outside the
    pile mask (open space, whatever the photo shows there: a dark wall or floor) the grey level
    is the pile's brightest first, so that no dark edge is interpolated into the pile.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The open space and the outside of the pile mask (uint8, 1 where true), both on the fine
        grid.
    """
    outside = (~pile_mask).astype(np.uint8)
    fine_outside = cv2.resize(outside, None, fx=subpixels, fy=subpixels, interpolation=cv2.INTER_NEAREST)
    open_grey = np.where(pile_mask, grey, grey[pile_mask].max()).astype(np.float32)
    fine_grey = cv2.resize(open_grey, None, fx=subpixels, fy=subpixels, interpolation=cv2.INTER_LINEAR)
    fine_open = (fine_grey > threshold).view(np.uint8)
    return cv2.bitwise_or(fine_open, fine_outside), fine_outside


def _void_cores(open_space, outside, radius_px):
    """The open space eroded by a disc, labelled, less the parts that reach outside the pile.

    The erosion thresholds a Euclidean distance transform (a pixel's edge lies half a pixel
    beyond its centre), so its disc is round at any fractional radius.

    Parameters
    ----------
    open_space, outside : numpy.ndarray of uint8
        1 where open (background or outside the pile), and 1 outside the pile mask.
    radius_px : float
        The disc's radius.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The cores' labels (float32 image, 0 where no void core is) and, per label, whether it
        is a void (bool).
    """
    reach_px = radius_px + 0.5  # from a pixel centre to the far edge of the disc about it
    core = (cv2.distanceTransform(open_space, cv2.DIST_L2, cv2.DIST_MASK_5) > reach_px).view(np.uint8)
    # Diagonal neighbours are connected: the discs about two cores a pixel diagonal apart overlap.
    n_labels, labels = cv2.connectedComponents(core, connectivity=8, ltype=cv2.CV_32S)
    is_void = np.ones(n_labels, dtype=bool)
    is_void[0] = False
    is_void[labels[outside.view(bool)]] = False
    for edge in (labels[0], labels[-1], labels[:, 0], labels[:, -1]):
        is_void[edge] = False
    return np.where(is_void, np.arange(n_labels), 0).astype(np.float32)[labels], is_void


def _grown_voids(cores, is_void, open_space, radius_px):
    """Grow each void core back by the disc, one pixel more, within the open space.

    The discrete core stops up to a pixel short of the true one, and the open space's own edge
    bounds the void. Where two grown voids meet (across a neck narrower than the tolerance) the
    higher label wins.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray)
        Per void: area, column and row of the centroid, all in pixels.
    """
    grow_px = int(np.floor(radius_px + 1.5))
    disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * grow_px + 1, 2 * grow_px + 1))
    grown_image = cv2.dilate(cores, disc)
    grown = (grown_image > 0) & (open_space > 0)
    rows, cols = np.nonzero(grown)
    grown_labels = grown_image[grown].astype(np.intp)
    area_px = np.bincount(grown_labels, minlength=is_void.size)
    keep = np.flatnonzero(is_void & (area_px > 0))
    col_px = np.bincount(grown_labels, weights=cols, minlength=is_void.size)[keep] / area_px[keep]
    row_px = np.bincount(grown_labels, weights=rows, minlength=is_void.size)[keep] / area_px[keep]
    return area_px[keep], col_px, row_px


def voids_from_image(image, pile_mask, px_per_d, gap_tol_d, length_d, frame=None, threshold=None,
                     line_width_d=LINE_WIDTH_D, subpixels=SUBPIXELS):
    """The voids of a backlit photo: segmented bright background enclosed inside the pile.

    Everything outside ``pile_mask`` counts as open space (as beyond the walls, the floor and
    the free surface in :func:`voids_from_table`), so background connected to it is no void.
    Which open space is connected is decided on a grid ``subpixels`` times finer than the
    photo's (grey levels interpolated linearly): where the opened space between two rods
    narrows to a neck thinner than a pixel, the photo's own grid may have no pixel centre in
    the neck and would cut one void in two, which the exact route counts once. Each void is
    then grown back and measured on the photo's grid, from every pixel that holds its core.

    Parameters
    ----------
    image : numpy.ndarray
        Grey or colour photo: background bright, rods dark.
    pile_mask : numpy.ndarray of bool
        (H, W): the pile region (inside the walls, above the floor), e.g. :func:`cell_mask`.
    px_per_d : float
        Image scale, pixels per rod diameter D.
    gap_tol_d : float
        Gap tolerance in D; the applied one may be larger (see :func:`opening_radius_px`).
    length_d : float
        Rod length L in D, the unit of ``area_L2``.
    frame : rodsim.frame.ImageFrame, optional
        Where the pile sits in the image, for centroids in pile coordinates; by default the
        pile origin is at the bottom-left pixel centre.
    threshold : float, optional
        See :func:`background_mask`.
    line_width_d : float
        Width of the rods' bright axial line, in D (the middle third, as in the reference photos).
    subpixels : int
        Fine grid cells per photo pixel along each axis for the connectivity (1: the photo's
        own grid).

    Returns
    -------
    pandas.DataFrame
        As :func:`voids_from_table` (``area_d2``, ``area_L2``, ``x``, ``y``);
        ``attrs["gap_tol_d"]`` holds the tolerance applied.
    """
    radius_px = opening_radius_px(px_per_d, gap_tol_d, line_width_d)
    if int(subpixels) != subpixels or subpixels < 1:
        raise InputError(f"subpixels: must be a positive integer, got {subpixels!r}")
    subpixels = int(subpixels)
    pile_mask = np.asarray(pile_mask, dtype=bool)
    grey = _grey_image(image, pile_mask)
    if threshold is None:
        threshold = _otsu_threshold(grey, pile_mask)
    fine_open, fine_outside = _fine_background(grey, pile_mask, threshold, subpixels)
    fine_cores, is_void = _void_cores(fine_open, fine_outside, radius_px * subpixels)
    # a photo pixel holds the largest label among its fine cells (a k x k block maximum)
    cores = cv2.dilate(fine_cores, np.ones((subpixels, subpixels), np.uint8), anchor=(0, 0))[::subpixels, ::subpixels]
    open_space = ((grey > threshold) | ~pile_mask).astype(np.uint8)
    area_px, col_px, row_px = _grown_voids(cores, is_void, open_space, radius_px)
    if frame is None:
        frame = ImageFrame(px_per_d=px_per_d, origin_x_px=0.0, origin_y_px=pile_mask.shape[0] - 1.0)
    x, y = frame.pixel_to_pile_xy(col_px, row_px)
    voids = _void_table(area_px / px_per_d**2, x, y, length_d)
    voids.attrs["gap_tol_d"] = 2.0 * radius_px / px_per_d
    return voids


def cell_mask(image_shape, frame, box_width_d, top_d=None):
    """Pixels whose centres lie inside the cell: walls at x = 0 and ``box_width_d``, above the
    floor y = 0 and, if given, below ``top_d`` (all D), for an image of ``image_shape``."""
    rows, cols = np.mgrid[0 : image_shape[0], 0 : image_shape[1]]
    x, y = frame.pixel_to_pile_xy(cols, rows)
    inside = (x >= 0) & (x <= box_width_d) & (y >= 0)
    return inside & (y <= top_d) if top_d is not None else inside


def void_distribution(area_L2, bins_per_decade=5):
    """V(A): the void-size distribution in logarithmic bins, as a percentage of all voids.

    Parameters
    ----------
    area_L2 : array_like
        Void areas in L^2.
    bins_per_decade : int
        Logarithmic bins per factor of 10 in area; bin edges are powers of 10^(1/bins_per_decade).

    Returns
    -------
    pandas.DataFrame
        ``area_L2`` (geometric bin centre), ``area_lo_L2``, ``area_hi_L2``, ``count``,
        ``percent`` (of all voids), ``V_percent_per_L2`` (the density V(A): percent per unit
        area in L^2, the quantity that falls as A^-beta). Empty when there are no voids.
    """
    if int(bins_per_decade) != bins_per_decade or bins_per_decade < 1:
        raise InputError(f"bins_per_decade: must be a positive integer, got {bins_per_decade!r}")
    area_L2 = np.asarray(area_L2, dtype=float)
    area_L2 = area_L2[area_L2 > 0]
    columns = ["area_L2", "area_lo_L2", "area_hi_L2", "count", "percent", "V_percent_per_L2"]
    if area_L2.size == 0:
        return pd.DataFrame(columns=columns)
    log_lo = np.floor(np.log10(area_L2.min()) * bins_per_decade)
    log_hi = np.floor(np.log10(area_L2.max()) * bins_per_decade) + 1
    edges = 10.0 ** (np.arange(log_lo, log_hi + 1) / bins_per_decade)
    counts = np.histogram(area_L2, bins=edges)[0]
    percent = 100.0 * counts / area_L2.size
    return pd.DataFrame(
        {
            "area_L2": np.sqrt(edges[:-1] * edges[1:]),
            "area_lo_L2": edges[:-1],
            "area_hi_L2": edges[1:],
            "count": counts,
            "percent": percent,
            "V_percent_per_L2": percent / np.diff(edges),
        },
        columns=columns,
    )
