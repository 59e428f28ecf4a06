"""The fast routes of the measures against the straightforward computations they replace."""

import numpy as np
import pandas as pd
import pytest
import shapely

from rodvision.measures import measure_pile, orientational_correlation, voids, voids_from_table
from rodvision.measures.arrangement import union_rings
from rodvision.measures.convex import convex_intersections, vertex_arrays
from rodvision.measures.rods import outline_vertices, rod_arrays, rod_polygons


def _random_table(seed, n_rods=250, width_d=50.0, height_d=35.0, length_d=8.0):
    rng = np.random.default_rng(seed)
    return pd.DataFrame({
        "x": rng.uniform(0.0, width_d, n_rods),
        "y": rng.uniform(0.0, height_d, n_rods),
        "angle_deg": rng.uniform(-90.0, 90.0, n_rods),
        "length": length_d,
        "diameter": 1.0,
    })


@pytest.mark.parametrize("seed, shape, grow_d", [(0, "rectangle", 0.0), (1, "rectangle", 0.2), (2, "spherocylinder", 0.0),
                                                 (3, "spherocylinder", 0.15), (4, "rectangle", 0.5)])
def test_union_rings_match_the_shapely_union(seed, shape, grow_d):
    outlines = rod_polygons(rod_arrays(_random_table(seed)), shape, grow_d=grow_d, quad_segs=4)
    vertices, ring_index, signed_area = union_rings(*vertex_arrays(outlines))
    union = shapely.union_all(outlines)
    parts = shapely.get_parts(union)
    holes = np.sort([shapely.Polygon(ring).area for part in parts for ring in part.interiors])
    shells = np.sort(shapely.area(shapely.polygons(shapely.get_exterior_ring(parts))))
    assert holes.size > 20  # a real test: the table has many holes
    np.testing.assert_allclose(np.sort(-signed_area[signed_area < 0]), holes, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(np.sort(signed_area[signed_area > 0]), shells, rtol=1e-9, atol=1e-9)
    rings = shapely.polygons(shapely.linearrings(vertices, indices=ring_index))
    assert shapely.area(shapely.symmetric_difference(shapely.union_all(rings[signed_area > 0]).difference(
        shapely.union_all(rings[signed_area < 0])), union)) < 1e-9


@pytest.mark.parametrize("polygons", [
    [shapely.box(0, 0, 1, 1), shapely.box(1, 0, 2, 1)],  # a shared edge
    [shapely.box(0, 0, 2, 1), shapely.box(1, 0, 3, 1)],  # edges along each other
    [shapely.box(0, 0, 1, 1), shapely.Polygon([(1, 0.5), (2, 0), (2, 1)])],  # a vertex on an edge
    [shapely.box(0, 0, 1, 1), shapely.box(0, 0, 1, 1)],  # the same square twice
    [shapely.box(0, 0, 1, 1), shapely.Polygon([(0.5, 0.5), (2, 0.5), (2, 0.5), (2, 2)])],  # an edge of no length
])
def test_union_rings_give_up_where_the_arrangement_is_not_generic(polygons):
    assert union_rings(*vertex_arrays(np.array(polygons, dtype=object))) is None


def test_union_rings_of_crossing_squares():
    square = shapely.box(0, 0, 2, 2)
    diamond = shapely.Polygon([(1, -0.5), (2.5, 1), (1, 2.5), (-0.5, 1)])
    vertices, ring_index, signed_area = union_rings(*vertex_arrays(np.array([square, diamond.reverse()], dtype=object)))
    assert signed_area.tolist() == pytest.approx([square.union(diamond).area])
    assert np.unique(ring_index).tolist() == [0]
    assert shapely.Polygon(vertices).symmetric_difference(square.union(diamond)).area < 1e-12


@pytest.mark.parametrize("seed, shape, gap_tol_d", [(5, "rectangle", 0.25), (6, "spherocylinder", 0.1), (7, "rectangle", 0.0)])
def test_voids_are_those_of_the_general_union(monkeypatch, seed, shape, gap_tol_d):
    table = _random_table(seed, n_rods=300)
    fast = voids_from_table(table, gap_tol_d, shape)
    monkeypatch.setattr(voids, "union_rings", lambda x, y, start: None)  # always the general union
    general = voids_from_table(table, gap_tol_d, shape)
    assert len(fast) == len(general) > 50
    pd.testing.assert_frame_equal(fast, general, check_exact=False, rtol=1e-9, atol=0.0)


def test_voids_of_a_disc_pile_are_those_of_the_general_union(monkeypatch):
    from rodsim.pile import build_pile

    table = build_pile(1, seed=2, shape="spherocylinder").table
    assert union_rings(*outline_vertices(rod_arrays(table), "spherocylinder", grow_d=0.025)) is not None
    fast = voids_from_table(table, 0.05, "spherocylinder")
    monkeypatch.setattr(voids, "union_rings", lambda x, y, start: None)
    general = voids_from_table(table, 0.05, "spherocylinder")
    assert len(fast) == len(general) > 50
    pd.testing.assert_frame_equal(fast, general, check_exact=False, rtol=1e-9, atol=0.0)


def test_voids_of_an_axis_aligned_frame_take_the_general_union():
    # four rods whose ends lie flush with their neighbours' sides: edges run along each other
    frame = pd.DataFrame({"x": [5.0, 5.0, 0.5, 9.5], "y": [0.5, 9.5, 5.0, 5.0], "angle_deg": [0.0, 0.0, 90.0, 90.0],
                          "length": 10.0, "diameter": 1.0})
    assert union_rings(*outline_vertices(rod_arrays(frame))) is None
    found = voids_from_table(frame, 0.0)
    assert len(found) == 1
    assert found["area_d2"].iloc[0] == pytest.approx(64.0)
    assert found[["x", "y"]].iloc[0].tolist() == pytest.approx([5.0, 5.0])


@pytest.mark.parametrize("shape, grow_d", [("rectangle", 0.0), ("rectangle", 0.3), ("spherocylinder", 0.0), ("spherocylinder", 0.1)])
def test_outline_vertices_are_the_shapely_outlines(shape, grow_d):
    rods = rod_arrays(pd.concat([_random_table(13, n_rods=50), _random_table(14, n_rods=5, length_d=1.0)]))  # discs too
    x, y, start = outline_vertices(rods, shape, grow_d=grow_d, quad_segs=4)
    expected = rod_polygons(rods, shape, grow_d=grow_d, quad_segs=4)
    assert np.diff(start).tolist() == (shapely.get_num_coordinates(expected) - 1).tolist()
    found = shapely.polygons(shapely.linearrings(np.column_stack([x, y]), indices=np.repeat(np.arange(rods.n), np.diff(start))))
    assert (shapely.area(shapely.symmetric_difference(found, expected)) < 1e-11).all()
    assert (shapely.is_ccw(shapely.get_exterior_ring(found))).all()


def test_convex_intersections_match_shapely():
    rng = np.random.default_rng(8)
    rods = rod_arrays(_random_table(9, n_rods=120, width_d=20.0, height_d=20.0))
    rectangles = rod_polygons(rods)
    stadiums = rod_polygons(rods, "spherocylinder", quad_segs=8)
    first = np.concatenate([rectangles, stadiums, shapely.reverse(rectangles)])
    second = np.concatenate([rectangles[rng.permutation(120)], rectangles[rng.permutation(120)], stadiums[rng.permutation(120)]])
    found, positive = convex_intersections(first, second)
    expected = shapely.intersection(first, second)
    assert positive.tolist() == (shapely.area(expected) > 1e-12).tolist()
    assert 40 < positive.sum() < 360  # some pairs overlap, some do not
    np.testing.assert_allclose(shapely.area(found), shapely.area(expected[positive]), rtol=1e-9)
    assert (shapely.area(shapely.symmetric_difference(found, expected[positive])) < 1e-9).all()


def test_convex_intersections_of_touching_and_nested_squares():
    unit = shapely.box(0, 0, 1, 1)
    pairs = [(unit, shapely.box(1, 0, 2, 1)), (unit, shapely.box(2, 2, 3, 3)), (unit, shapely.box(0.25, 0.25, 0.5, 0.5)),
             (shapely.box(-1, -1, 2, 2), unit)]
    found, positive = convex_intersections(*(np.array(side, dtype=object) for side in zip(*pairs)))
    assert positive.tolist() == [False, False, True, True]
    assert shapely.area(found).tolist() == pytest.approx([0.0625, 1.0])


@pytest.mark.parametrize("seed, r_max_L, dr_L", [(10, 3.0, 0.05), (11, 0.6, 0.1), (12, 20.0, 0.5)])
def test_orientational_correlation_matches_every_pair(seed, r_max_L, dr_L):
    table = _random_table(seed, n_rods=200)
    found = orientational_correlation(table, r_max_L=r_max_L, dr_L=dr_L)
    i, j = np.triu_indices(len(table), k=1)
    x, y, theta = table["x"].to_numpy(), table["y"].to_numpy(), np.deg2rad(table["angle_deg"].to_numpy())
    n_bins = len(found)
    r_L = np.hypot(x[i] - x[j], y[i] - y[j]) / table["length"].mean()
    near = r_L <= n_bins * dr_L
    index = np.minimum((r_L[near] / dr_L).astype(int), n_bins - 1)
    counts = np.bincount(index, minlength=n_bins)
    sums = np.bincount(index, weights=np.cos(2.0 * (theta[i] - theta[j]))[near], minlength=n_bins)
    assert found["pairs"].tolist() == counts.tolist()
    assert counts.sum() > 500
    with np.errstate(invalid="ignore"):
        np.testing.assert_allclose(found["Q_tilde"], sums / counts, rtol=1e-9, atol=1e-12)


def test_measures_without_curves_are_the_same_scalars_and_voids():
    table = _random_table(14, n_rods=300)
    full = measure_pile(table, box_width_d=50.0, n_bootstrap=20)
    bare = measure_pile(table, box_width_d=50.0, n_bootstrap=20, with_curves=False)
    assert bare.curves == {} and len(full.curves) == 7
    assert bare.scalars == full.scalars
    pd.testing.assert_frame_equal(bare.voids, full.voids)


def test_a_tilted_rod_inside_a_tilted_cage_takes_the_arrangement():
    from test_measures_cases import cage, rod_table

    gap_tol_d = 0.1
    frame = cage(tilt_deg=27.0)
    frame.loc[:1, "length"] += 1.0  # the long rods' ends no longer flush with the short rods' sides
    with_island = pd.concat([frame, rod_table(30.0, 20.0, 10.0, 4.0)], ignore_index=True)
    assert union_rings(*outline_vertices(rod_arrays(with_island), grow_d=0.5 * gap_tol_d, quad_segs=64)) is not None
    found = voids_from_table(with_island, gap_tol_d=gap_tol_d, quad_segs=64)
    opened_cage_d2 = 12.0 * 8.0 - (4.0 - np.pi) * (0.5 * gap_tol_d) ** 2  # its corners rounded by the opening
    assert len(found) == 1
    assert found["area_d2"].iloc[0] == pytest.approx(opened_cage_d2 - 4.0, rel=1e-7)
    assert found[["x", "y"]].iloc[0].tolist() == pytest.approx([30.0, 20.0], abs=1e-6)
