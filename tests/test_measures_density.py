"""Packing fraction, number density and excluded areas against exact answers."""

import numpy as np
import pytest
import shapely

from rodvision.measures import Window, excluded_area, number_density, packing_fraction, rcm_number_density
from rodvision.measures.rods import rod_arrays, rod_polygons
from test_measures_cases import brick, rod_table


def test_brick_packing_fraction_is_exact_over_whole_periods():
    row_gap = 0.05
    table, width, _ = brick(n_rows=12, n_per_row=8, row_gap_d=row_gap, tip_gap_d=0.0)
    period = 1.0 + row_gap
    window = Window(x_min=13.0, x_max=width - 17.0, y_min=2 * period, y_max=9 * period)
    assert packing_fraction(table, window.polygon()) == pytest.approx(1.0 / period, rel=1e-12)


def test_packing_fraction_counts_overlaps_once():
    table = rod_table([5.0, 5.0], [0.5, 0.5], [0.0, 0.0], 10.0)  # two identical rods
    assert packing_fraction(table, shapely.box(0, 0, 10, 2)) == pytest.approx(0.5)


def test_number_density_counts_centres_in_the_window():
    table, width, _ = brick(n_rows=10, n_per_row=6, row_gap_d=0.0, tip_gap_d=0.0)
    window = Window(0.0, width, 0.0, 10.0)
    assert number_density(table, window) == pytest.approx(len(table) / (width * 10.0))
    assert np.isnan(number_density(table, Window(0.0, 0.0, 0.0, 1.0)))


def minkowski_excluded_area(length, diameter, n_angles=2000):
    """Mean area of A + (-B) over relative angles, by shapely convex hulls of vertex sums."""
    corners = 0.5 * np.array([[-length, -diameter], [length, -diameter], [length, diameter], [-length, diameter]])
    areas = []
    for gamma in (np.arange(n_angles) + 0.5) * np.pi / n_angles:
        turn = np.array([[np.cos(gamma), -np.sin(gamma)], [np.sin(gamma), np.cos(gamma)]])
        sums = (corners[:, None, :] - (corners @ turn.T)[None, :, :]).reshape(-1, 2)
        areas.append(shapely.MultiPoint(sums).convex_hull.area)
    return np.mean(areas)


@pytest.mark.parametrize("length", [10.0, 40.0])
def test_rectangle_excluded_area_matches_minkowski_sums(length):
    assert excluded_area(length, 1.0, "rectangle") == pytest.approx(minkowski_excluded_area(length, 1.0), rel=1e-5)


def test_excluded_areas_tend_to_balberg_for_slender_rods():
    balberg = excluded_area(1000.0)
    assert balberg == pytest.approx(2 / np.pi * 1e6)
    for shape in ("rectangle", "spherocylinder"):
        assert excluded_area(1000.0, 1e-3, shape) == pytest.approx(balberg, rel=1e-5)
    # a spherocylinder as long as it is wide is a disc: excluded area pi D^2
    assert excluded_area(1.0, 1.0, "spherocylinder") == pytest.approx(np.pi)


def test_rcm_number_density():
    assert rcm_number_density(3.2, 100.0) == pytest.approx(2 * 3.2 / (2 / np.pi * 1e4))


def test_spherocylinder_packing_fraction_uses_the_stadium_area():
    table = rod_table(10.0, 5.0, 30.0, 12.0)
    stadium_area = (12.0 - 1.0) * 1.0 + np.pi / 4
    region = shapely.box(0, 0, 20, 10)
    assert packing_fraction(table, region, "spherocylinder") == pytest.approx(stadium_area / 200.0, rel=1e-4)
    assert packing_fraction(table, region, "rectangle") == pytest.approx(12.0 / 200.0, rel=1e-12)


def test_packing_fraction_of_overlapping_sets_equals_the_polygon_union():
    # a star of rods through one point (every subset overlaps: the terms of inclusion-exclusion
    # outgrow the table, so it is unioned) and a chain of pairwise and threefold overlaps
    rng = np.random.default_rng(3)
    star = rod_table(np.full(12, 20.0), np.full(12, 10.0), np.linspace(-80.0, 85.0, 12), 12.0)
    chain = rod_table(5.0 + 1.5 * np.arange(30) + rng.uniform(-0.2, 0.2, 30), 25.0 + rng.uniform(-0.5, 0.5, 30),
                      rng.uniform(60.0, 120.0, 30) - 90.0, 6.0)
    region = shapely.box(2.0, 3.0, 45.0, 30.0)
    for table in (star, chain):
        union = shapely.union_all(rod_polygons(rod_arrays(table))).intersection(region).area
        assert packing_fraction(table, region) == pytest.approx(union / region.area, rel=1e-12)
