"""The cell finder reports only the walls and floor a photo shows, and the rotation only from them.

Most photos here are drawn with plain numpy and cv2 (no rodsim optics): a grey background, dark
rods drawn by cv2.line as thick as a diameter, dark wall and floor bands, turned by a known angle
with cv2.warpAffine; the others are crops of rodsim.render photos, which show no walls.
"""

import json

import cv2
import numpy as np
import pandas as pd
import pytest

from rodsim.errors import InputError
from rodsim.render import CONDITIONS, render_photo, write_photo
from rodvision.analyze import analyze_photo, summary_row
from rodvision.cli import main
from rodvision.detection.matching import match_rods
from rodvision.detection.pile_region import find_cell, find_pile_region

D_PX = 6
ROWS, COLS = 400, 600
WALL_D = 4.0  # wide enough that a band turned by 5 degrees stays in the frame on every row
NO_EDGE = {"left_wall": False, "right_wall": False, "floor": False}


def _drawn_photo(walls=(False, False, False), rotation_deg=0.0, angle_deg=None, n_rods=150, seed=0, front_lit=False):
    """A grey photo of rods (length 10 D) drawn with cv2, with the wall and floor bands asked for.

    ``walls`` is (left, right, floor); ``angle_deg`` None gives rods at random angles, else all
    within a degree of it. The scene is drawn larger, turned counter-clockwise by
    ``rotation_deg`` about its centre and cut to ROWS x COLS; ``front_lit`` inverts it (bright
    rods and bands on a dark background).
    """
    rng = np.random.default_rng(seed)
    pad = 80
    scene = np.full((ROWS + 2 * pad, COLS + 2 * pad), 0.8, np.float32)
    half_length_px = 5 * D_PX
    for _ in range(n_rods):
        centre = rng.uniform(0, scene.shape[1]), rng.uniform(0, scene.shape[0])
        angle = np.deg2rad(rng.uniform(-90, 90) if angle_deg is None else angle_deg + rng.normal(0.0, 1.0))
        step = np.array([np.cos(angle), -np.sin(angle)]) * half_length_px
        tip0, tip1 = (tuple(int(v) for v in np.round(np.add(centre, sign * step))) for sign in (-1, 1))
        cv2.line(scene, tip0, tip1, 0.35, D_PX, cv2.LINE_AA)
    wall_px = int(WALL_D * D_PX)
    left, right, floor = walls
    if left:
        scene[:, : pad + wall_px] = 0.25
    if right:
        scene[:, pad + COLS - wall_px :] = 0.25
    if floor:
        scene[pad + ROWS - wall_px :] = 0.25
    centre_px = ((scene.shape[1] - 1) / 2.0, (scene.shape[0] - 1) / 2.0)
    turn = cv2.getRotationMatrix2D(centre_px, rotation_deg, 1.0)  # counter-clockwise as seen
    scene = cv2.warpAffine(scene, turn, scene.shape[::-1], flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    photo = cv2.GaussianBlur(scene[pad : pad + ROWS, pad : pad + COLS], (0, 0), 0.3 * D_PX)
    photo = photo + rng.normal(0.0, 0.02, photo.shape).astype(np.float32)
    return np.clip(1.0 - photo if front_lit else photo, 0.0, 1.0)


def _assert_window(cell, shape):
    assert cell.found == NO_EDGE and cell.is_window
    assert cell.rotation_deg == 0.0 and not cell.rotation_found and cell.rotation_source == "none"
    assert (cell.origin_x_px, cell.origin_y_px, cell.width_px) == (-0.5, shape[0] - 0.5, float(shape[1]))


# --------------------------------------------------------------------------- no walls: no rotation


@pytest.mark.parametrize("angle_deg, n_rods", [(None, 150), (20.0, 150), (20.0, 400), (-45.0, 400), (3.0, 150)])
@pytest.mark.parametrize("seed", [1, 2])
def test_a_photo_without_walls_reports_none_and_no_rotation_however_aligned_its_rods(angle_deg, n_rods, seed):
    # all rods at 20 degrees is what made the old finder report a rotation of about 20 degrees
    image = _drawn_photo(angle_deg=angle_deg, n_rods=n_rods, seed=seed)
    _assert_window(find_cell(image), image.shape)


def test_a_front_lit_photo_without_walls_reports_none():
    image = _drawn_photo(angle_deg=20.0, n_rods=400, seed=3, front_lit=True)
    _assert_window(find_cell(image), image.shape)


def test_the_pile_region_of_a_window_is_the_whole_photo_with_its_origin_at_the_lower_left_corner():
    image = _drawn_photo(angle_deg=20.0, seed=4)
    region = find_pile_region(image, float(D_PX))
    assert region.pile_mask.all() and np.all(region.surface_y_px == -0.5)
    assert region.box_width_d == pytest.approx(COLS / D_PX)
    x_d, y_d = region.frame.pixel_to_pile_xy(np.array([-0.5, COLS - 0.5]), np.array([ROWS - 0.5, -0.5]))
    np.testing.assert_allclose(x_d, [0.0, COLS / D_PX], atol=1e-9)
    np.testing.assert_allclose(y_d, [0.0, ROWS / D_PX], atol=1e-9)
    row = region.to_dict()
    assert (row["x_from"], row["y_from"], row["box_width_from"]) == ("photo_edge", "photo_edge", "photo")
    assert row["rotation_found"] is False and row["rotation_deg"] == 0.0


# --------------------------------------------------------------------------- walls seen: rotation from them


@pytest.mark.parametrize("rotation_deg", [0.0, 1.0, -2.5, 4.0, -5.0])
@pytest.mark.parametrize("angle_deg", [None, 20.0])
def test_walls_drawn_at_a_known_rotation_are_found_and_give_it(rotation_deg, angle_deg):
    # measured: within 0.023 degree on the photos of this file
    image = _drawn_photo(walls=(True, True, True), rotation_deg=rotation_deg, angle_deg=angle_deg, seed=5)
    cell = find_cell(image)
    assert cell.found == {"left_wall": True, "right_wall": True, "floor": True}
    assert cell.rotation_found and cell.rotation_source == "walls" and cell.polarity == "dark"
    assert cell.rotation_deg == pytest.approx(rotation_deg, abs=0.05)
    assert cell.width_px == pytest.approx(COLS - 2 * WALL_D * D_PX, abs=1.5)


@pytest.mark.parametrize("walls", [(True, False, False), (False, True, False), (False, False, True), (True, True, False)])
@pytest.mark.parametrize("rotation_deg", [0.0, 2.0, -3.5])
def test_each_wall_and_the_floor_are_found_on_their_own(walls, rotation_deg):
    image = _drawn_photo(walls=walls, rotation_deg=rotation_deg, seed=6)
    cell = find_cell(image)
    assert cell.found == dict(zip(("left_wall", "right_wall", "floor"), walls))
    assert cell.rotation_found and cell.rotation_deg == pytest.approx(rotation_deg, abs=0.05)
    if rotation_deg == 0.0:  # the sides not seen are the photo's edges
        left, right, floor = walls
        assert (cell.origin_x_px == -0.5) != left
        assert (cell.origin_x_px + cell.width_px == COLS - 0.5) != right
        assert (cell.origin_y_px == ROWS - 0.5) != floor


@pytest.mark.parametrize("rotation_deg", [0.0, 2.0, -4.0])
def test_a_front_lit_photo_with_bright_walls_gives_them_and_the_rotation(rotation_deg):
    dark = find_cell(_drawn_photo(walls=(True, True, True), rotation_deg=rotation_deg, seed=7))
    bright = find_cell(_drawn_photo(walls=(True, True, True), rotation_deg=rotation_deg, seed=7, front_lit=True))
    assert bright.polarity == "bright" and bright.found == dark.found == {"left_wall": True, "right_wall": True, "floor": True}
    assert bright.rotation_deg == pytest.approx(rotation_deg, abs=0.05)
    for name in ("origin_x_px", "origin_y_px", "width_px"):
        assert getattr(bright, name) == pytest.approx(getattr(dark, name), abs=0.5)


def test_a_given_rotation_overrides_the_walls_and_refuses_nonsense():
    image = _drawn_photo(walls=(True, True, True), rotation_deg=2.0, seed=8)
    cell = find_cell(image, rotation_deg=1.0)
    assert cell.rotation_deg == 1.0 and cell.rotation_source == "given" and not cell.rotation_found
    assert all(cell.found.values())
    window = find_cell(_drawn_photo(seed=8), rotation_deg=-1.5)
    assert window.rotation_deg == -1.5 and window.rotation_source == "given" and window.is_window
    for bad in ("2", float("nan"), 60.0, True):
        with pytest.raises(InputError, match="^rotation_deg: must be a number of degrees"):
            find_cell(image, rotation_deg=bad)


# --------------------------------------------------------------------------- crops of rendered photos, analyze


PX_PER_D = 8


def _lattice_pile(seed=0):
    """Twelve rods of aspect ratio 10 at random angles on a 12 D lattice (their discs never meet)."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid([8.5, 20.5, 32.5, 44.5], [7.0, 19.0, 31.0])
    return pd.DataFrame({"x": x.ravel(), "y": y.ravel(), "angle_deg": rng.uniform(-89.0, 90.0, 12), "length": 10.0,
                         "diameter": 1.0})


@pytest.fixture(scope="module")
def cropped(tmp_path_factory):
    """A typical render cut inside the walls and above the floor (no edge in view), written as PNG."""
    photo = render_photo(_lattice_pile(), PX_PER_D, box_width_d=53.0, **CONDITIONS["typical"], seed=2)
    first_row, first_col = 2 * PX_PER_D, 3 * PX_PER_D  # below the top margin, beyond the 2 D wall band
    last_row = int(photo.frame.origin_y_px) - PX_PER_D  # a diameter above the floor
    image = photo.image[first_row:last_row, first_col:-first_col]
    folder = tmp_path_factory.mktemp("crops")
    path = folder / "inside.png"
    cv2.imwrite(str(path), image)
    truth = photo.truth.assign(x_px=photo.truth["x_px"] - first_col, y_px=photo.truth["y_px"] - first_row)
    return path, image, truth


def test_a_crop_of_a_rendered_photo_is_a_window_of_the_pile(cropped):
    path, image, truth = cropped
    analysis = analyze_photo(path, diameter_px=float(PX_PER_D), length_px=10.0 * PX_PER_D)
    cell = analysis.region.cell
    _assert_window(cell, image.shape)
    assert analysis.region.pile_mask.all()
    matching = match_rods(analysis.rods, truth)
    assert matching.n_matched >= 8
    found = analysis.rods.iloc[matching.detected_index]
    seen = truth.iloc[matching.truth_index]
    # pile coordinates from the photo's lower-left corner, in D
    np.testing.assert_allclose(found["x"], (seen["x_px"] + 0.5) / PX_PER_D, atol=0.25)
    np.testing.assert_allclose(found["y"], (image.shape[0] - 0.5 - seen["y_px"]) / PX_PER_D, atol=0.25)
    np.testing.assert_allclose(found["angle_deg"], found["angle_seen_deg"])
    row = summary_row(analysis)
    assert (row["rotation_deg"], row["rotation_found"], row["rotation_source"]) == (0.0, False, "none")
    assert (row["x_from"], row["y_from"], row["box_width_from"]) == ("photo_edge", "photo_edge", "photo")
    assert row["box_width_d"] == pytest.approx(image.shape[1] / PX_PER_D)


def test_the_cli_rotation_overrides_and_the_summary_says_whether_it_was_found(cropped, tmp_path):
    path, _, _ = cropped
    sizes = ["--diameter-px", str(PX_PER_D), "--length-px", str(10 * PX_PER_D), "--no-progress"]
    main_rows = {}
    for name, extra in (("found", []), ("given", ["--rotation-deg", "1.5"])):
        out = tmp_path / name
        with pytest.raises(SystemExit) as exit_info:
            main(["analyze", str(path), "--out", str(out), *sizes, *extra])
        assert exit_info.value.code == 0
        report = json.loads((out / "summary.json").read_text())
        main_rows[name] = report["photos"][0]
        rods = pd.read_csv(out / "inside.rods.csv")
        turned = (rods["angle_seen_deg"] - rods["angle_deg"] + 90.0) % 180.0 - 90.0
        np.testing.assert_allclose(turned, 1.5 if extra else 0.0, atol=1e-6)
        assert "rotation_deg" in pd.read_csv(out / "summary.csv").columns
    assert (main_rows["found"]["rotation_deg"], main_rows["found"]["rotation_found"]) == (0.0, False)
    assert (main_rows["given"]["rotation_deg"], main_rows["given"]["rotation_found"]) == (1.5, False)
    assert main_rows["given"]["rotation_source"] == "given"
    assert json.loads((tmp_path / "given" / "summary.json").read_text())["settings"]["rotation_deg"] == 1.5


def test_a_rendered_photo_with_walls_reports_them_and_its_rotation(tmp_path):
    photo = render_photo(_lattice_pile(), PX_PER_D, box_width_d=53.0, **CONDITIONS["hard"], seed=3, rotation_deg=3.0)
    write_photo(photo, tmp_path / "walls.png")
    analysis = analyze_photo(tmp_path / "walls.png", diameter_px=float(PX_PER_D), length_px=10.0 * PX_PER_D)
    row = summary_row(analysis)
    assert row["rotation_found"] is True and row["rotation_source"] == "walls"
    assert row["rotation_deg"] == pytest.approx(3.0, abs=0.1)
    assert (row["x_from"], row["y_from"], row["box_width_from"]) == ("left_wall", "floor", "walls")
    given = analyze_photo(tmp_path / "walls.png", diameter_px=float(PX_PER_D), length_px=10.0 * PX_PER_D, rotation_deg=2.0)
    assert given.region.cell.rotation_deg == 2.0 and given.region.cell.rotation_source == "given"


def test_rods_lying_on_the_floor_do_not_hide_it():
    # a settled pile: in half the floor's strips a rod lies along the floor band, a diameter above it
    from rodsim.pile import build_pile

    pile = build_pile(20, 1, width_d=80.0, n_rods=80)
    photo = render_photo(pile.table, 5.0, box_width_d=pile.meta["box_width"], **CONDITIONS["hard"], seed=1)
    cell = find_cell(photo.image.astype(np.float32) / np.iinfo(photo.image.dtype).max)
    assert all(cell.found.values())
    assert cell.origin_y_px == pytest.approx(photo.frame.origin_y_px, abs=0.5)  # measured 0.33 px
    assert cell.rotation_deg == pytest.approx(0.0, abs=0.1)  # measured 0.075 degree


def _narrow_photo(rotation_deg, seed=0, rows=480, cols=150):
    """A tall narrow view of the right wall and the floor, with rods lying along the floor on part of it."""
    rng = np.random.default_rng(seed)
    pad = 80
    scene = np.full((rows + 2 * pad, cols + 2 * pad), 0.8, np.float32)
    wall_px = int(WALL_D * D_PX)
    floor_top = pad + rows - wall_px
    scene[:, pad + cols - wall_px:] = 0.25
    scene[floor_top:] = 0.25
    # rods lying on the floor over the left 60 % of it, two deep in places
    for layer in range(2):
        y = floor_top - D_PX * (layer + 0.5)
        x_end = pad + int((0.6 - 0.25 * layer) * cols)
        cv2.line(scene, (0, int(round(y))), (x_end, int(round(y))), 0.35, D_PX, cv2.LINE_AA)
    for _ in range(40):
        c = rng.uniform(pad, pad + cols - wall_px), rng.uniform(pad, floor_top - 3 * D_PX)
        a = np.deg2rad(rng.uniform(-90, 90)); step = np.array([np.cos(a), -np.sin(a)]) * 5 * D_PX
        t0, t1 = (tuple(int(v) for v in np.round(np.add(c, s * step))) for s in (-1, 1))
        cv2.line(scene, t0, t1, 0.35, D_PX, cv2.LINE_AA)
    turn = cv2.getRotationMatrix2D(((scene.shape[1] - 1) / 2, (scene.shape[0] - 1) / 2), rotation_deg, 1.0)
    scene = cv2.warpAffine(scene, turn, scene.shape[::-1], flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    photo = cv2.GaussianBlur(scene[pad:pad + rows, pad:pad + cols], (0, 0), 0.3 * D_PX)
    return np.clip(photo + rng.normal(0, 0.02, photo.shape).astype(np.float32), 0, 1)

@pytest.mark.parametrize("rotation_deg", [-4.0, -2.0, 3.0])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_long_wall_outweighs_a_short_floor_with_rods_lying_on_it(rotation_deg, seed):
    # the floor's few strips, stepped by the rods on it, lean by another angle than the wall's
    cell = find_cell(_narrow_photo(rotation_deg, seed))
    assert cell.found["right_wall"] and cell.rotation_found
    assert cell.rotation_deg == pytest.approx(rotation_deg, abs=0.1)


def _walls_with_rods_against_them(rotation_deg, seed):
    """A backlit photo of a cell's walls and floor with opaque rods as dark as the walls lying end
    to end against each wall (a rod's width into the cell) along a quarter to a third of its
    height, turned by ``rotation_deg``."""
    rng = np.random.default_rng(seed)
    pad, wall_px = 80, int(WALL_D * D_PX)
    scene = np.full((ROWS + 2 * pad, COLS + 2 * pad), 0.8, np.float32)
    scene[:, : pad + wall_px] = scene[:, pad + COLS - wall_px :] = scene[pad + ROWS - wall_px :] = 0.25
    for inner, side in ((pad + wall_px, 1), (pad + COLS - wall_px, -1)):  # rods end to end, 4-8 L along each wall
        top = pad + int(rng.uniform(0.1, 0.3) * ROWS)
        scene[top : top + int(rng.uniform(0.25, 0.35) * ROWS), min(inner, inner + side * D_PX) : max(inner, inner + side * D_PX)] = 0.25
    turn = cv2.getRotationMatrix2D(((scene.shape[1] - 1) / 2, (scene.shape[0] - 1) / 2), rotation_deg, 1.0)
    scene = cv2.warpAffine(scene, turn, scene.shape[::-1], flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    photo = cv2.GaussianBlur(scene[pad : pad + ROWS, pad : pad + COLS], (0, 0), 0.3 * D_PX)
    return np.clip(photo + rng.normal(0, 0.02, photo.shape).astype(np.float32), 0, 1)


@pytest.mark.parametrize("rotation_deg", [0.0, 1.5, -3.0])
@pytest.mark.parametrize("seed", [0, 1])
def test_walls_are_found_where_rods_as_dark_as_they_lie_against_them(rotation_deg, seed):
    cell = find_cell(_walls_with_rods_against_them(rotation_deg, seed))
    assert cell.found == {"left_wall": True, "right_wall": True, "floor": True}
    assert cell.rotation_deg == pytest.approx(rotation_deg, abs=0.1)
