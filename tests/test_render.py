"""The photo renderer: geometry of the truth, the look of the rods, reproducibility, bad input."""

import numpy as np
import pandas as pd
import pytest
import shapely
from scipy.ndimage import map_coordinates

from rodsim import optics
from rodsim.errors import InputError
from rodsim.render import CONDITIONS, TOP_MARGIN_D, WALL_D, render_photo, write_photo


def _rods(x, y, angle_deg, length=12.0, diameter=1.0):
    x = np.atleast_1d(np.asarray(x, dtype=float))
    return pd.DataFrame({"x": x, "y": np.broadcast_to(y, x.shape), "angle_deg": np.broadcast_to(angle_deg, x.shape),
                         "length": np.broadcast_to(length, x.shape), "diameter": np.broadcast_to(diameter, x.shape)})


def _separated_rods(seed, n_side=5, length=12.0):
    """Rods on a grid, one per cell of side length + 2 D, random angles and sub-pixel offsets."""
    rng = np.random.default_rng(seed)
    pitch = length + 2.0
    centres = (np.arange(n_side) + 0.5) * pitch
    x, y = (grid.ravel() for grid in np.meshgrid(centres, centres))
    x = x + rng.uniform(-0.5, 0.5, x.size)
    return _rods(x, y + 1.0, rng.uniform(-89.9, 90.0, x.size), length), n_side * pitch


def _darkness(photo):
    """Background level minus image, as float (0 on clear background)."""
    background = optics.BACKGROUND_LEVEL * (2 ** photo.meta["bit_depth"] - 1)
    return background - photo.image.astype(float)


def _principal_axis(weights):
    """Weighted centroid (x_px, y_px) and principal-axis angle (deg, counter-clockwise as seen)."""
    y_px, x_px = np.indices(weights.shape, dtype=float)
    total = weights.sum()
    cx, cy = (weights * x_px).sum() / total, (weights * y_px).sum() / total
    dx, dy = x_px - cx, -(y_px - cy)  # dy up, so the angle is counter-clockwise as seen
    cov = np.array([[(weights * dx * dx).sum(), (weights * dx * dy).sum()],
                    [(weights * dx * dy).sum(), (weights * dy * dy).sum()]]) / total
    evals, evecs = np.linalg.eigh(cov)
    major = evecs[:, np.argmax(evals)]
    angle = np.rad2deg(np.arctan2(major[1], major[0]))
    return cx, cy, (angle + 90.0) % 180.0 - 90.0


def _angle_difference_deg(a, b):
    return abs((a - b + 90.0) % 180.0 - 90.0)


@pytest.mark.parametrize("px_per_d", [2.0, 5.0, 8.0])
def test_image_size_follows_from_the_box_and_the_scale(px_per_d):
    table = _rods([10.0, 30.0], 0.5, 0.0)
    photo = render_photo(table, px_per_d, box_width_d=40.0)
    height_d = 1.0 + WALL_D + TOP_MARGIN_D  # top of the flat rods is y = 1
    assert photo.image.shape == (round(height_d * px_per_d), round((40.0 + 2 * WALL_D) * px_per_d))
    assert photo.image.dtype == np.uint8


def test_walls_and_floor_are_dark_bands_and_the_cell_is_bright():
    photo = render_photo(_rods([20.0], 5.0, 90.0), 5.0, box_width_d=40.0)
    column = lambda x_d: int(round(photo.frame.pile_to_pixel_xy(x_d, 10.0)[0]))  # noqa: E731
    row = lambda y_d: int(round(photo.frame.pile_to_pixel_xy(5.0, y_d)[1]))  # noqa: E731
    background = optics.BACKGROUND_LEVEL * 255
    clear = photo.image[row(10.0), column(5.0)]
    assert abs(clear - background) <= 1
    for dark in (photo.image[row(10.0), column(-1.0)], photo.image[row(10.0), column(41.0)],
                 photo.image[row(-1.0), column(5.0)]):
        assert dark < 0.1 * background


@pytest.mark.parametrize("shape", ["rectangle", "spherocylinder"])
@pytest.mark.parametrize("angle_deg, x, y", [(0.0, 10.0, 6.0), (31.7, 10.23, 6.61), (-72.4, 9.87, 7.38), (90.0, 10.41, 6.5)])
def test_single_rod_centroid_and_axis_are_where_the_truth_says(shape, angle_deg, x, y):
    photo = render_photo(_rods([x], y, angle_deg), 6.0, box_width_d=20.0, shape=shape)
    darkness = _darkness(photo)
    rows, cols = photo.image.shape
    frame_x, frame_y = photo.frame.pile_to_pixel_xy([0.0, 20.0], [0.0, 0.0])
    cell = np.zeros_like(darkness, dtype=bool)
    cell[: int(frame_y[0]) - 1, int(np.ceil(frame_x[0])) + 1 : int(frame_x[1]) - 1] = True
    cx, cy, axis_deg = _principal_axis(np.where(cell, darkness, 0.0))
    truth = photo.truth.iloc[0]
    assert abs(cx - truth.x_px) < 0.02 and abs(cy - truth.y_px) < 0.02
    assert _angle_difference_deg(axis_deg, truth.angle_deg) < 0.05


def test_rod_darkness_integrates_to_the_rod_area_from_shapely():
    """A uniformly black rod (no bright line) removes exactly its area of light."""
    table = _rods([10.3, 25.1], [6.2, 5.7], [23.0, -61.0], length=[12.0, 9.0])
    for shape in ("rectangle", "spherocylinder"):
        photo = render_photo(table, 7.0, box_width_d=36.0, shape=shape, rim_contrast=1.0, line_contrast=0.0,
                             bit_depth=16)
        darkness = _darkness(photo) / (optics.BACKGROUND_LEVEL * 65535)
        for rod in photo.truth.itertuples():
            outline = _outline_px(rod, shape)
            x0, y0, x1, y1 = (int(v) for v in np.round(outline.bounds))
            window = darkness[y0 - 2 : y1 + 3, x0 - 2 : x1 + 3].sum()
            assert window == pytest.approx(outline.area, rel=2e-3)


@pytest.mark.parametrize("shape, tolerance", [("rectangle", 1e-4), ("spherocylinder", 3e-3)])
@pytest.mark.parametrize("px_per_d", [2.0, 6.0])
@pytest.mark.parametrize("angle_deg", [0.0, 17.3, 45.0, -63.0, 90.0])
def test_edge_pixels_are_covered_as_shapely_says(shape, tolerance, px_per_d, angle_deg):
    """Each pixel's darkness of a black rod is its area of overlap with the outline (shapely)."""
    table = _rods([10.37], 9.21, angle_deg)
    photo = render_photo(table, px_per_d, box_width_d=22.0, shape=shape, rim_contrast=1.0, line_contrast=0.0,
                         bit_depth=16)
    darkness = _darkness(photo) / (optics.BACKGROUND_LEVEL * 65535)
    outline = _outline_px(photo.truth.iloc[0], shape)
    x0, y0, x1, y1 = (int(v) for v in np.round(outline.bounds))
    rows, cols = np.mgrid[y0 - 1 : y1 + 2, x0 - 1 : x1 + 2]
    pixels = shapely.box(cols.ravel() - 0.5, rows.ravel() - 0.5, cols.ravel() + 0.5, rows.ravel() + 0.5)
    coverage = shapely.area(shapely.intersection(pixels, outline))
    rendered = darkness[rows.ravel(), cols.ravel()]
    assert np.count_nonzero((coverage > 0.02) & (coverage < 0.98)) >= 4  # the test sees partial pixels
    assert np.max(np.abs(rendered - coverage)) < tolerance


def _outline_px(rod, shape):
    """The rod outline in pixel coordinates, built with shapely (independent of the renderer)."""
    theta = np.deg2rad(rod.angle_deg)
    axis = np.array([np.cos(theta), -np.sin(theta)])
    centre = np.array([rod.x_px, rod.y_px])
    radius = rod.diameter_px / 2
    core = rod.length_px / 2 - (radius if shape == "spherocylinder" else 0.0)
    segment = shapely.LineString([centre - core * axis, centre + core * axis])
    return segment.buffer(radius, cap_style="round" if shape == "spherocylinder" else "flat", quad_segs=256)


@pytest.mark.parametrize("condition, px_per_d", [
    *((condition, px_per_d) for condition in ("clean", "typical") for px_per_d in (3.0, 5.0, 10.0)),
    ("hard", 5.0), ("hard", 10.0),  # at 3 px/D the hard line (1 px, weak, JPEG 75) is lost in the noise
])
def test_truth_axis_lies_on_the_bright_line(condition, px_per_d):
    """Sampled along each truth axis the photo is brighter than along the dark flanks (0.3 D off it).

    0.3 D lies between the bright line (|offset| < D/6) and the rim (D/2), where the blur does not
    yet bring in the background.
    """
    table, box_d = _separated_rods(seed=int(px_per_d))
    photo = render_photo(table, px_per_d, box_width_d=box_d, seed=3, **CONDITIONS[condition])
    image = photo.image.astype(float)
    brighter = []
    for rod in photo.truth.itertuples():
        theta = np.deg2rad(rod.angle_deg)
        axis = np.array([np.cos(theta), -np.sin(theta)])
        across = np.array([-axis[1], axis[0]])
        along = np.linspace(-0.35, 0.35, 40) * rod.length_px
        centre = np.array([rod.x_px, rod.y_px]) + along[:, None] * axis

        def mean_at(offset_d):
            points = centre + offset_d * rod.diameter_px * across
            return map_coordinates(image, [points[:, 1], points[:, 0]], order=1).mean()

        brighter.append(mean_at(0.0) > max(mean_at(0.3), mean_at(-0.3)) + 5)
    assert np.mean(brighter) == 1.0


def test_bright_line_covers_the_middle_third_of_the_width():
    photo = render_photo(_rods([10.0], 5.0, 0.0), 30.0, box_width_d=20.0)
    rod = photo.truth.iloc[0]
    column = int(round(rod.x_px))
    rows = np.arange(int(rod.y_px - rod.diameter_px), int(rod.y_px + rod.diameter_px) + 1)
    profile = photo.image[rows, column].astype(float)
    inside = np.abs(rows - rod.y_px) < rod.diameter_px / 2
    rim_level = profile[inside].min()
    half = (profile[inside].max() + rim_level) / 2
    bright_width_d = np.count_nonzero(inside & (profile > half)) / rod.diameter_px
    assert bright_width_d == pytest.approx(1 / 3, abs=0.07)
    assert rim_level < 0.2 * optics.BACKGROUND_LEVEL * 255


def test_camera_rotation_turns_the_truth_and_the_rods_together():
    table = _rods([9.6], 9.3, 12.0)
    photo = render_photo(table, 6.0, box_width_d=20.0, rotation_deg=4.0)
    truth = photo.truth.iloc[0]
    assert truth.angle_deg == pytest.approx(16.0) and truth.angle_pile_deg == pytest.approx(12.0)
    rod = np.hypot(*np.subtract(np.indices(photo.image.shape)[::-1], np.array([truth.x_px, truth.y_px])[:, None, None]))
    darkness = np.where(rod < 0.6 * truth.length_px, _darkness(photo), 0.0)
    cx, cy, axis_deg = _principal_axis(darkness)
    assert abs(cx - truth.x_px) < 0.02 and abs(cy - truth.y_px) < 0.02
    assert _angle_difference_deg(axis_deg, truth.angle_deg) < 0.05


def test_same_seed_same_bytes_and_another_seed_other_noise(tmp_path):
    table, box_d = _separated_rods(seed=1, n_side=2)
    first = render_photo(table, 5.0, box_width_d=box_d, seed=7, **CONDITIONS["hard"])
    again = render_photo(table, 5.0, box_width_d=box_d, seed=7, **CONDITIONS["hard"])
    other = render_photo(table, 5.0, box_width_d=box_d, seed=8, **CONDITIONS["hard"])
    assert np.array_equal(first.image, again.image) and not np.array_equal(first.image, other.image)
    write_photo(first, tmp_path / "a.png")
    write_photo(again, tmp_path / "b.png")
    for suffix in (".png", ".truth.csv", ".render.json"):
        assert (tmp_path / f"a{suffix}").read_bytes() == (tmp_path / f"b{suffix}").read_bytes()


def test_written_photo_reads_back_as_the_image_and_truth(tmp_path):
    import cv2

    from rodsim.rodtable import read_rod_table

    table, box_d = _separated_rods(seed=2, n_side=2)
    for bit_depth, quality in ((8, 80), (16, None)):
        photo = render_photo(table, 5.0, box_width_d=box_d, bit_depth=bit_depth, jpeg_quality=quality, photon_noise=0.02)
        paths = write_photo(photo, tmp_path / f"photo{bit_depth}.png")
        assert np.array_equal(cv2.imread(str(paths["image"]), cv2.IMREAD_UNCHANGED), photo.image)
        back = read_rod_table(paths["truth"], require_pixels=True)
        np.testing.assert_allclose(back[["x_px", "y_px", "angle_deg"]], photo.truth[["x_px", "y_px", "angle_deg"]])
    assert photo.image.dtype == np.uint16


@pytest.mark.parametrize("kwargs, name", [
    ({"px_per_d": 1.0}, "px_per_d"), ({"px_per_d": 31.0}, "px_per_d"), ({"blur_d": -0.1}, "blur_d"),
    ({"bit_depth": 12}, "bit_depth"), ({"jpeg_quality": 101}, "jpeg_quality"),
    ({"jpeg_quality": 90, "bit_depth": 16}, "jpeg_quality"), ({"shape": "ellipse"}, "shape"),
    ({"gradient": 1.0}, "gradient"), ({"rotation_deg": 60.0}, "rotation_deg"), ({"px_per_d": "5"}, "px_per_d"),
])
def test_nonsense_parameters_raise_one_line_errors_naming_them(kwargs, name):
    with pytest.raises(InputError, match=f"^{name}: ") as info:
        render_photo(_rods([5.0], 1.0, 0.0), **{"px_per_d": 5.0, **kwargs})
    assert "\n" not in str(info.value)


def test_malformed_table_raises_input_error():
    with pytest.raises(InputError, match="angle_deg"):
        render_photo(pd.DataFrame({"x": [1.0], "y": [1.0], "length": [12.0], "diameter": [1.0]}))


def _run_rodsim(argv):
    from rodsim.cli_common import run_cli

    return run_cli("rodsim", "test", "rodsim.commands", argv)


def test_cli_takes_the_cell_from_the_pile_json_and_writes_photo_and_truth(tmp_path):
    import json

    from rodsim.rodtable import read_rod_table, write_rod_table

    table, _ = _separated_rods(seed=4, n_side=2)
    write_rod_table(table, tmp_path / "pile.csv")
    (tmp_path / "pile.json").write_text(json.dumps({"box_width": 50.0, "shape": "spherocylinder"}))
    out = tmp_path / "photos" / "photo.png"
    assert _run_rodsim(["render", str(tmp_path / "pile.csv"), "--px-per-d", "4", "--condition", "typical",
                        "--jpeg-quality", "90", "--no-progress", "--out", str(out)]) == 0
    meta = json.loads((tmp_path / "photos" / "photo.render.json").read_text())
    assert meta["image_width_px"] == round((50.0 + 2 * WALL_D) * 4)
    assert meta["shape"] == "spherocylinder" and meta["jpeg_quality"] == 90 and meta["photon_noise"] == 0.03
    truth = read_rod_table(tmp_path / "photos" / "photo.truth.csv", require_pixels=True)
    assert np.allclose(truth["x_px"], (table["x"] + WALL_D) * 4 - 0.5)


def test_cli_condition_names_are_the_presets():
    from rodsim.commands.render import CONDITION_NAMES

    assert tuple(CONDITIONS) == CONDITION_NAMES


@pytest.mark.parametrize("content, argv, message", [
    (None, [], "no such file"),
    ("x,y\n1,2\n", [], "missing column"),
    ("x,y,angle_deg,length,diameter\n1,2,0,12,1\n", ["--px-per-d", "1"], "px_per_d"),
])
def test_cli_bad_input_gives_a_one_line_error(tmp_path, capsys, content, argv, message):
    table = tmp_path / "pile.csv"
    if content is not None:
        table.write_text(content)
    assert _run_rodsim(["render", str(table), "--out", str(tmp_path / "photo.png"), *argv]) == 2
    error = capsys.readouterr().err
    assert message in error and error.count("\n") == 1
    assert not (tmp_path / "photo.png").exists()


def _clear_cell_photo(**options):
    """A 60 D x ~20 D cell holding one short rod in a corner, 16-bit so that counts are fine."""
    return render_photo(_rods([1.0], 14.0, 90.0, length=2.0), 6.0, box_width_d=60.0, bit_depth=16, **options)


def _pixel_of(photo, x_d, y_d):
    column, row = photo.frame.pile_to_pixel_xy(x_d, y_d)
    return int(round(float(row))), int(round(float(column)))


def test_noise_levels_are_fractions_of_the_background_level():
    photo = _clear_cell_photo(photon_noise=0.03, read_noise=0.0, seed=5)
    background = optics.BACKGROUND_LEVEL * 65535
    (r0, c0), (r1, c1) = _pixel_of(photo, 10.0, 12.0), _pixel_of(photo, 50.0, 2.0)
    clear = photo.image[r0:r1, c0:c1].astype(float)
    assert clear.std() / background == pytest.approx(0.03, rel=0.03)
    wall = photo.image[r0:r1, 1 : int(WALL_D * 6) - 2].astype(float)  # left wall passes WALL_TRANSMISSION
    from rodsim.render import WALL_TRANSMISSION
    assert wall.std() / background == pytest.approx(0.03 * np.sqrt(WALL_TRANSMISSION), rel=0.05)
    read = _clear_cell_photo(read_noise=0.02, seed=5).image[r0:r1, 1 : int(WALL_D * 6) - 2].astype(float)
    assert read.std() / background == pytest.approx(0.02, rel=0.05)


def test_illumination_gradient_and_vignetting_follow_their_definitions():
    flat = _clear_cell_photo()
    graded = _clear_cell_photo(gradient=0.3).image.astype(float)
    vignetted = _clear_cell_photo(vignetting=0.2).image.astype(float)
    rows, cols = flat.image.shape
    row, left = _pixel_of(flat, 5.0, 8.0)
    right = _pixel_of(flat, 55.0, 8.0)[1]
    gradient_light = lambda c: 1.0 - 0.3 * c / (cols - 1)  # noqa: E731  light falls towards +x
    assert graded[row, right] / graded[row, left] == pytest.approx(gradient_light(right) / gradient_light(left), abs=1e-4)
    centre_row, centre_col = (rows - 1) / 2, (cols - 1) / 2
    corner_sq = centre_row**2 + centre_col**2
    vignette_light = lambda r, c: 1.0 - 0.2 * ((r - centre_row) ** 2 + (c - centre_col) ** 2) / corner_sq  # noqa: E731
    brightest = vignette_light(np.floor(centre_row), np.floor(centre_col))  # the image is normalised to its best-lit pixel
    for c in (left, right, cols // 2):
        ratio = vignetted[row, c] / flat.image[row, c]
        assert ratio == pytest.approx(vignette_light(row, c) / brightest, abs=1e-4)


def test_blur_is_a_gaussian_of_the_given_full_width_at_half_maximum():
    photo = _clear_cell_photo(blur_d=1.0)  # 6 px FWHM, sigma 2.55 px
    row = _pixel_of(photo, 30.0, 10.0)[0]
    edge = photo.image[row, : int(2 * WALL_D * 6)].astype(float)  # across the left wall's inner edge
    spread = np.diff(edge)
    positions = np.arange(spread.size)
    mean = (spread * positions).sum() / spread.sum()
    variance = (spread * (positions - mean) ** 2).sum() / spread.sum()
    sigma_px = 1.0 * 6.0 / optics.FWHM_PER_SIGMA
    # The wall edge lies on a pixel boundary (WALL_D * 6 px from the image edge), so before the
    # blur it is a clean one-pixel step and the spread of the blurred edge is the PSF's alone.
    assert photo.frame.origin_x_px == pytest.approx(WALL_D * 6 - 0.5)
    assert variance == pytest.approx(sigma_px**2, rel=0.01)


@pytest.mark.parametrize("shape", ["rectangle", "spherocylinder"])
def test_bright_line_fades_near_the_cut_ends(shape):
    photo = render_photo(_rods([10.0], 5.0, 0.0), 20.0, box_width_d=20.0, shape=shape)
    rod = photo.truth.iloc[0]
    row = int(round(rod.y_px))
    along_d = lambda u_d: photo.image[row, int(round(rod.x_px + u_d * rod.diameter_px))]  # noqa: E731
    middle, near_tip, tip = along_d(0.0), along_d(5.5), along_d(5.9)
    assert middle > near_tip > tip
    assert near_tip - tip > 0.1 * (middle - tip)
    for u_d in (2.0, 3.0, 4.5):  # full brightness from one diameter in from the tip
        assert along_d(u_d) == middle


def test_without_a_box_the_cell_is_the_extent_of_the_rods():
    table = _rods([3.0, 20.0], [4.0, 2.5], [90.0, 0.0], length=[6.0, 10.0])  # spans x 2.5 .. 25, y 1 .. 7
    photo = render_photo(table, 4.0)
    assert photo.meta["cell_d"] == pytest.approx({"x_left": 2.5, "x_right": 25.0, "y_floor": 1.0, "y_top": 7.0})
    assert photo.image.shape == (round((6.0 + WALL_D + TOP_MARGIN_D) * 4), round((22.5 + 2 * WALL_D) * 4))
    assert photo.truth["x_px"].tolist() == pytest.approx([(3.0 - 2.5 + WALL_D) * 4 - 0.5, (20.0 - 2.5 + WALL_D) * 4 - 0.5])
