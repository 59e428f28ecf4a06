"""Voids from a rod table and from a photo: hand-built cages with known areas, and agreement."""

import numpy as np
import pandas as pd
import pytest
import shapely
from scipy.spatial import cKDTree

from rodsim.errors import InputError
from rodsim.render import render_photo
from rodvision.measures import void_distribution, voids_from_image, voids_from_table
from rodvision.measures.rods import rod_arrays, rod_polygons, union_of_rods
from rodvision.measures.voids import cell_mask, opening_radius_px
from test_measures_cases import cage, disc_lattice, opened_square_void_area, rod_table, sample_corner

HALF_WIDTH, HALF_HEIGHT = 6.0, 4.0
BOX_WIDTH_D = 60.0


def opened_rectangle_area(gap_tol_d):
    """A rectangular void opened by a disc of radius g loses (4 - pi) g^2 at its corners."""
    return 4 * HALF_WIDTH * HALF_HEIGHT - (4 - np.pi) * (0.5 * gap_tol_d) ** 2


def photo_voids(table, px_per_d, gap_tol_d, box_width_d=BOX_WIDTH_D):
    photo = render_photo(table, px_per_d=px_per_d, box_width_d=box_width_d)
    mask = cell_mask(photo.image.shape, photo.frame, box_width_d)
    return voids_from_image(photo.image, mask, px_per_d, gap_tol_d, float(table["length"].mean()), frame=photo.frame)


@pytest.mark.parametrize("tilt_deg", [0.0, 27.0])
@pytest.mark.parametrize("gap_tol_d", [0.05, 0.4])
def test_cage_void_from_table_has_the_exact_area(tilt_deg, gap_tol_d):
    table = cage(half_width=HALF_WIDTH, half_height=HALF_HEIGHT, tilt_deg=tilt_deg)
    voids = voids_from_table(table, gap_tol_d)
    assert len(voids) == 1
    # the round corners of the grown rods are polygons: 4 segments a quarter circle by default
    assert voids["area_d2"].iloc[0] == pytest.approx(opened_rectangle_area(gap_tol_d), rel=1e-4)
    fine = voids_from_table(table, gap_tol_d, quad_segs=64)["area_d2"].iloc[0]
    assert fine == pytest.approx(opened_rectangle_area(gap_tol_d), rel=1e-6)
    assert voids["area_L2"].iloc[0] == pytest.approx(voids["area_d2"].iloc[0] / 11.0**2)  # mean length (14+14+8+8)/4
    assert (voids["x"].iloc[0], voids["y"].iloc[0]) == pytest.approx((30.0, 20.0), abs=1e-9)


@pytest.mark.parametrize("gap_tol_d", [0.05, 0.3])
def test_voids_of_a_square_lattice_of_discs_have_the_exact_area(gap_tol_d):
    voids = voids_from_table(disc_lattice(5, 4), gap_tol_d, "spherocylinder", quad_segs=64)
    assert len(voids) == 4 * 3  # one void in each square of four discs
    # the discs are 256-gons here, 8e-5 D^2 short of circles
    np.testing.assert_allclose(voids["area_d2"], opened_square_void_area(gap_tol_d), rtol=0.0, atol=1e-4)
    assert sorted(zip(voids["x"].round(6), voids["y"].round(6))) == [(c + 1.0, r + 1.0) for c in range(4) for r in range(3)]


@pytest.mark.parametrize("tilt_deg", [0.0, 27.0, 45.0])
def test_cage_void_from_photo_matches_the_exact_area(tilt_deg):
    table = cage(half_width=HALF_WIDTH, half_height=HALF_HEIGHT, tilt_deg=tilt_deg)
    voids = photo_voids(table, px_per_d=10.0, gap_tol_d=0.2)
    applied = voids.attrs["gap_tol_d"]
    assert applied == pytest.approx(2 * opening_radius_px(10.0, 0.2) / 10.0)
    assert len(voids) == 1
    assert voids["area_d2"].iloc[0] == pytest.approx(opened_rectangle_area(applied), rel=0.01)
    assert (voids["x"].iloc[0], voids["y"].iloc[0]) == pytest.approx((30.0, 20.0), abs=0.05)


def test_a_gap_wider_than_the_tolerance_opens_the_cage():
    leaky = cage(junction_gap_d=0.3)
    assert len(voids_from_table(leaky, gap_tol_d=0.2)) == 0
    assert len(voids_from_table(leaky, gap_tol_d=0.4)) == 1
    assert len(photo_voids(cage(junction_gap_d=1.0), px_per_d=10.0, gap_tol_d=0.2)) == 0
    assert len(photo_voids(cage(junction_gap_d=0.2), px_per_d=10.0, gap_tol_d=0.2)) == 1


def test_a_narrow_gap_does_not_join_two_voids():
    # a divider across the middle of the cage stops 0.1 D short of the top and bottom rods
    divided = pd.concat([cage(), rod_table(30.0, 20.0, 90.0, 2 * HALF_HEIGHT - 0.2)], ignore_index=True)
    both_halves = voids_from_table(divided, gap_tol_d=0.4)
    assert len(both_halves) == 2
    assert sorted(both_halves["x"]) == pytest.approx([30.0 - 3.25, 30.0 + 3.25], abs=1e-6)
    assert len(voids_from_table(divided, gap_tol_d=0.05)) == 1
    assert len(photo_voids(divided, px_per_d=10.0, gap_tol_d=0.4)) == 2


def test_a_void_with_a_narrow_neck_is_one_void_by_both_routes():
    # a divider stands on the bottom rod of the cage and stops short of the top rod by the
    # photo's tolerance and half a pixel more: the opened space of the cage passes through a
    # neck half a pixel wide, which the photo's own pixel grid does not resolve
    px_per_d = 10.0
    applied_d = 2 * opening_radius_px(px_per_d, 0.2) / px_per_d
    gap_d = applied_d + 0.5 / px_per_d
    divider = rod_table(30.0, 20.0 - 0.5 * gap_d, 90.0, 2 * HALF_HEIGHT - gap_d)
    necked = pd.concat([cage(), divider], ignore_index=True)
    from_table = voids_from_table(necked, applied_d)
    assert len(from_table) == 1
    assert len(voids_from_table(necked, gap_d + 0.01)) == 2
    from_photo = photo_voids(necked, px_per_d=px_per_d, gap_tol_d=0.2)
    assert from_photo.attrs["gap_tol_d"] == pytest.approx(applied_d)
    assert len(from_photo) == 1
    assert from_photo["area_d2"].iloc[0] == pytest.approx(from_table["area_d2"].iloc[0], rel=0.01)


def test_a_rod_inside_a_void_is_not_empty_space():
    with_island = pd.concat([cage(), rod_table(30.0, 20.0, 0.0, 4.0)], ignore_index=True)
    voids = voids_from_table(with_island, gap_tol_d=0.1, quad_segs=64)
    assert len(voids) == 1
    assert voids["area_d2"].iloc[0] == pytest.approx(opened_rectangle_area(0.1) - 4.0, rel=1e-7)


def test_space_against_a_wall_or_the_floor_is_not_a_void():
    # three rods against the left wall, and three on the floor, each enclosing space with it
    against_wall = rod_table([6.5, 6.5, 12.5], [5.5, 14.5, 10.0], [0.0, 0.0, 90.0], [13.0, 13.0, 8.0])
    on_floor = rod_table([30.5, 43.5, 37.0], [4.0, 4.0, 8.5], [90.0, 90.0, 0.0], [8.0, 8.0, 14.0])
    table = pd.concat([against_wall, on_floor], ignore_index=True)
    assert len(voids_from_table(table, gap_tol_d=0.2)) == 0
    assert len(photo_voids(table, px_per_d=10.0, gap_tol_d=0.2)) == 0


def test_routes_agree_on_a_synthetic_photo_of_a_settled_pile():
    """The sample alpha 12 pile (made by the simulator), a corner of it rendered at 15 px per D."""
    corner = sample_corner()
    # The photo's right wall stands beyond the corner's rods: the table route knows no walls, so
    # space enclosed by rods that stick out of the corner would be a void by one route and open
    # to the wall by the other.
    box_width_d = float((corner["x"] + 0.5 * corner["length"]).max()) + 1.0
    from_photo = photo_voids(corner, px_per_d=15.0, gap_tol_d=0.2, box_width_d=box_width_d)
    from_table = voids_from_table(corner, from_photo.attrs["gap_tol_d"])
    # Voids of at least 3 D^2 (700 pixels): the same voids, with the same areas.
    large_table = from_table[from_table["area_d2"] >= 3.0]
    large_photo = from_photo[from_photo["area_d2"] >= 3.0]
    assert len(large_table) > 100
    assert abs(len(large_photo) - len(large_table)) <= 0.03 * len(large_table)
    distance, nearest = cKDTree(from_photo[["x", "y"]]).query(large_table[["x", "y"]])
    assert np.mean(distance < 1.0) > 0.95
    relative = from_photo["area_d2"].to_numpy()[nearest] / large_table["area_d2"].to_numpy() - 1
    assert abs(np.median(relative)) < 0.02
    assert large_photo["area_d2"].sum() == pytest.approx(large_table["area_d2"].sum(), rel=0.03)


def test_void_distribution_is_a_percentage_in_log_bins():
    areas = np.array([0.011, 0.012, 0.05, 0.3, 0.31, 2.0])
    distribution = void_distribution(areas, bins_per_decade=2)
    assert distribution["count"].sum() == 6
    assert distribution["percent"].sum() == pytest.approx(100.0)
    ratios = distribution["area_hi_L2"] / distribution["area_lo_L2"]
    np.testing.assert_allclose(ratios, np.sqrt(10.0))
    np.testing.assert_allclose(distribution["V_percent_per_L2"] * (distribution["area_hi_L2"] - distribution["area_lo_L2"]), distribution["percent"])
    assert void_distribution([]).empty


def test_translation_and_mirror_leave_voids_unchanged():
    table = pd.concat([cage(tilt_deg=10.0), cage(centre_x=50.0, half_width=3.0, tilt_deg=-20.0)], ignore_index=True)
    reference = voids_from_table(table, 0.2)
    moved = voids_from_table(table.assign(x=table["x"] + 17.3, y=table["y"] + 4.1), 0.2)
    mirrored = voids_from_table(table.assign(x=100.0 - table["x"], angle_deg=-table["angle_deg"]), 0.2)
    for other in (moved, mirrored):
        np.testing.assert_allclose(np.sort(other["area_d2"]), np.sort(reference["area_d2"]), rtol=1e-6)


def test_bad_inputs_are_refused():
    with pytest.raises(InputError, match="gap_tol_d"):
        voids_from_table(cage(), gap_tol_d=-0.1)
    image = np.full((20, 30), 200, dtype=np.uint8)
    with pytest.raises(InputError, match="pile_mask"):
        voids_from_image(image, np.ones((20, 31), bool), 5.0, 0.2, 12.0)
    with pytest.raises(InputError, match="uniform"):
        voids_from_image(image, np.ones((20, 30), bool), 5.0, 0.2, 12.0)
    with pytest.raises(InputError, match="px_per_d"):
        voids_from_image(image, np.ones((20, 30), bool), 0.0, 0.2, 12.0)
    with pytest.raises(InputError, match="subpixels"):
        voids_from_image(image, np.ones((20, 30), bool), 5.0, 0.2, 12.0, subpixels=1.5)


@pytest.mark.parametrize("shape", ["rectangle", "spherocylinder"])
@pytest.mark.parametrize("grow_d", [0.0, 0.1])
def test_union_of_rods_is_the_union_of_their_outlines(shape, grow_d):
    rng = np.random.default_rng(4)
    n = 60
    table = pd.DataFrame({"x": rng.uniform(0, 30, n), "y": rng.uniform(0, 20, n), "angle_deg": rng.uniform(-89, 90, n),
                          "length": 8.0, "diameter": rng.choice([1.0, 1.5], n)})
    rods = rod_arrays(table)
    union = union_of_rods(rods, shape, grow_d=grow_d)
    expected = shapely.union_all(rod_polygons(rods, shape, grow_d=grow_d))
    assert shapely.symmetric_difference(union, expected).area <= 1e-12 * expected.area
