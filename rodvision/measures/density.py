"""Packing fraction, number density and the random contact model (RCM) prediction.

Units: areas in D^2, number densities in rods per D^2 (times L^2 for ``N L^2``).
"""

import numpy as np
import shapely

from rodsim.geometry import shape_code
from rodvision.measures.contacts import contacts
from rodvision.measures.rods import rod_arrays, rod_polygons

CAP_SEGMENTS = 32  # per quarter circle of a spherocylinder's caps: their area is 0.04 % short


def packing_fraction(table, region, shape="rectangle"):
    """Area covered by rods inside ``region`` over the area of ``region``.

    Parameters
    ----------
    table : pandas.DataFrame
        A rod table.
    region : shapely.Geometry
        In pile coordinates (D): a :meth:`Window.polygon` or :meth:`FreeSurface.region`.
    shape : {"rectangle", "spherocylinder"}

    Returns
    -------
    float
        phi in [0, 1]; NaN when the region has no area. Rods that touch or overlap others (gap 0,
        common in detected tables) are merged by a polygon union so that no area counts twice;
        the others simply add their clipped areas.
    """
    return packing_fractions(table, [region], shape)[0]


def packing_fractions(table, regions, shape="rectangle"):
    """:func:`packing_fraction` of each of ``regions``, with the rod outlines and touching
    pairs worked out once for all of them.

    Returns
    -------
    list of float
    """
    if all(region.area <= 0 for region in regions):
        return [float("nan")] * len(regions)
    polygons = rod_polygons(rod_arrays(table), shape, quad_segs=CAP_SEGMENTS)
    touching = contacts(table, 0.0, shape)
    merged = np.zeros(len(polygons), dtype=bool)
    merged[touching["i"]] = merged[touching["j"]] = True
    return [_covered_fraction(polygons, merged, region) for region in regions]


def _covered_fraction(polygons, merged, region):
    """The fraction of ``region`` covered by ``polygons`` (``merged``: those to union first)."""
    if region.area <= 0:
        return float("nan")
    shapely.prepare(region)
    inside = shapely.intersects(region, polygons)
    whole = shapely.contains(region, polygons)
    alone_area = shapely.area(polygons[whole & ~merged]).sum()
    alone_area += shapely.area(shapely.intersection(polygons[inside & ~whole & ~merged], region)).sum()
    merged_area = shapely.union_all(shapely.intersection(polygons[inside & merged], region)).area
    return float((alone_area + merged_area) / region.area)


def number_density(table, window):
    """Rods whose centres lie in ``window`` (a :class:`Window`) per D^2; NaN for an empty window."""
    if window.is_empty:
        return float("nan")
    rods = rod_arrays(table)
    return float(np.count_nonzero(window.contains(rods.x, rods.y)) / window.area_d2)


def excluded_area(length_d, diameter_d=1.0, shape=None):
    """Mean excluded area of two randomly oriented rods, in D^2.

    ``shape=None`` gives Balberg's slender-stick limit (2 / pi) L^2. A convex shape of area a and
    perimeter p gives 2 a + p^2 / (2 pi): ``"rectangle"`` 2 L D + (2 / pi) (L + D)^2 and
    ``"spherocylinder"`` (2 / pi) l^2 + 4 l D + pi D^2 with l = L - D the straight part, since
    ``length`` is tip to tip.
    """
    if shape is None:
        return 2.0 / np.pi * length_d**2
    shape_code(shape)
    if shape == "rectangle":
        area, perimeter = length_d * diameter_d, 2.0 * (length_d + diameter_d)
    else:
        straight = length_d - diameter_d
        area = straight * diameter_d + np.pi * diameter_d**2 / 4.0
        perimeter = 2.0 * straight + np.pi * diameter_d
    return 2.0 * area + perimeter**2 / (2.0 * np.pi)


def rcm_number_density(contact_number, length_d, diameter_d=1.0, shape=None):
    """Random contact model: N = 2 <c> / A_excl, rods per D^2 (see :func:`excluded_area`)."""
    return 2.0 * contact_number / excluded_area(length_d, diameter_d, shape)
