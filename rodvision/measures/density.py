"""Packing fraction, number density and the random contact model (RCM) prediction.

Units: areas in D^2, number densities in rods per D^2 (times L^2 for ``N L^2``).
"""

import numpy as np
import shapely

from rodsim.geometry import shape_code
from rodvision.measures.contacts import contacts
from rodvision.measures.convex import convex_intersections
from rodvision.measures.rods import rod_arrays, rod_polygons

CAP_SEGMENTS = 32  # per quarter circle of a spherocylinder's caps: their area is 0.04 % short
MAX_OVERLAP_TERMS_PER_ROD = 8  # beyond this many overlapping sets per rod a union is cheaper


def packing_fraction(table, region, shape="rectangle"):
    """Area covered by rods inside ``region`` over the area of ``region``.

    Parameters
    ----------
    table : pandas.DataFrame or RodArrays
        A rod table.
    region : shapely.Geometry
        In pile coordinates (D): a :meth:`Window.polygon` or :meth:`FreeSurface.region`.
    shape : {"rectangle", "spherocylinder"}

    Returns
    -------
    float
        phi in [0, 1]; NaN when the region has no area. Where rods overlap (common in detected
        tables) the area counts once (see :func:`packing_fractions`).
    """
    return packing_fractions(table, [region], shape)[0]


def packing_fractions(table, regions, shape="rectangle", touching=None):
    """:func:`packing_fraction` of each of ``regions``, with the rod outlines and their
    overlaps worked out once for all of them.

    The covered area is the area of the union of the rod outlines, by inclusion-exclusion:
    the sum of the outlines' areas, less the areas of the overlaps of two, plus those of three,
    and so on (every piece clipped to the region). Only sets of rods that overlap pairwise can
    share area, and the outlines are convex, so the pieces are convex polygon intersections,
    far cheaper than a union of the whole pile and equal to it to rounding. A table in which
    many rods lie over one another (so many overlapping sets that the terms outgrow
    :data:`MAX_OVERLAP_TERMS_PER_ROD` per rod) is unioned instead.

    Parameters
    ----------
    table, shape
        As for :func:`packing_fraction`.
    regions : list of shapely.Geometry
    touching : pandas.DataFrame, optional
        Pairs of rods (``i``, ``j``, as from :func:`contacts`) among which are all that
        overlap; by default the contacts at gap 0 (the fewest: each pair costs an
        intersection).

    Returns
    -------
    list of float
    """
    if all(region.area <= 0 for region in regions):
        return [float("nan")] * len(regions)
    polygons = rod_polygons(rod_arrays(table), shape, quad_segs=CAP_SEGMENTS)
    if touching is None:
        touching = contacts(table, 0.0, shape)
    terms = _overlap_terms(polygons, touching["i"].to_numpy(), touching["j"].to_numpy())
    if terms is None:
        terms = [(1.0, np.array([shapely.union_all(polygons)]))]
    return [_covered_fraction(terms, region) for region in regions]


def _overlap_terms(polygons, i, j):
    """The inclusion-exclusion terms of the union of convex ``polygons``.

    Parameters
    ----------
    polygons : numpy.ndarray of shapely.Polygon
        Convex outlines.
    i, j : numpy.ndarray of int
        Every pair (i < j) of outlines that may overlap; outlines in no pair share no area.

    Returns
    -------
    list of (float, numpy.ndarray of shapely.Polygon) or None
        Per number k of rods in a set (k = 1, 2, ...): the sign (-1)^(k + 1) and the
        intersections of positive area of all sets of k rods. None when the sets of some size
        outnumber :data:`MAX_OVERLAP_TERMS_PER_ROD` times the rods.
    """
    n = polygons.size
    order = np.lexsort((j, i))
    i, j = i[order], j[order]
    pair_keys = i * n + j
    first_later = np.searchsorted(i, np.arange(n + 1))  # rod a's later neighbours: j[first_later[a]:first_later[a + 1]]
    sets, pieces, sign = np.arange(n)[:, None], polygons, 1.0
    terms = []
    while pieces.size:
        terms.append((sign, pieces))
        last = sets[:, -1]
        counts = first_later[last + 1] - first_later[last]
        if counts.sum() > MAX_OVERLAP_TERMS_PER_ROD * n:
            return None
        parent = np.repeat(np.arange(len(sets)), counts)
        starts = np.repeat(first_later[last] - np.cumsum(counts) + counts, counts)
        added = j[starts + np.arange(counts.sum())]
        # a set grows by a later neighbour of its last rod that overlaps every other rod too
        members = sets[parent, :-1]
        ok = np.isin(members * n + added[:, None], pair_keys).all(axis=1)
        parent, added = parent[ok], added[ok]
        grown, positive = convex_intersections(pieces[parent], polygons[added])
        sets = np.column_stack([sets[parent[positive]], added[positive]])
        pieces, sign = grown, -sign
    return terms


def _covered_fraction(terms, region):
    """The fraction of ``region`` covered by the union whose inclusion-exclusion ``terms``
    (as from :func:`_overlap_terms`) are given."""
    if region.area <= 0:
        return float("nan")
    shapely.prepare(region)
    covered = 0.0
    for sign, pieces in terms:
        inside = shapely.intersects(region, pieces)
        whole = shapely.contains(region, pieces)
        clipped = (shapely.area(pieces[whole]).sum()
                   + shapely.area(shapely.intersection(pieces[inside & ~whole], region)).sum())
        covered += sign * clipped
    return float(covered / region.area)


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
