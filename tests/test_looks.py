"""The randomised family of looks: reproducible draws over every class, photos that show the drawn
look, exact truth in crops, and bad looks refused. (Benchmarks draw looks from seed 10000 up.)"""

import json

import numpy as np
import pandas as pd
import pytest

from rodsim.errors import InputError
from rodsim.looks import (
    FRAMINGS,
    LOOK_CLASSES,
    check_look,
    draw_look,
    render_look_photo,
    rod_profiles,
)

DRAW_SEEDS = range(300)


def _rods(x, y, angle_deg, length=10.0):
    x = np.atleast_1d(np.asarray(x, dtype=float))
    return pd.DataFrame({"x": x, "y": np.broadcast_to(y, x.shape).astype(float),
                         "angle_deg": np.broadcast_to(angle_deg, x.shape).astype(float),
                         "length": np.full(x.shape, length), "diameter": np.ones(x.shape)})


def _grid_rods(seed, n_side=6, length=8.0):
    """Rods on a grid (pitch length + 2 D) with random angles, a pile-sized cell of them."""
    rng = np.random.default_rng(seed)
    centres = (np.arange(n_side) + 0.5) * (length + 2.0)
    x, y = (grid.ravel() for grid in np.meshgrid(centres, centres))
    return _rods(x + rng.uniform(-0.5, 0.5, x.size), y + 1.0, rng.uniform(-89.0, 90.0, x.size), length)


def _plain_look(look_class, **changes):
    """A drawn look with the camera made ideal (no blur, noise, light fall-off, blemishes, turn), 16 bit."""
    look = draw_look(1, look_class)
    look.update(blur_sigma_d=0.0, photon_noise=0.0, read_noise=0.0, gradient=0.0, vignetting=0.0, bit_depth=16,
                jpeg_quality=None, rotation_deg=0.0, framing="cell", show_left_wall=True, show_right_wall=True,
                show_floor=True, dust_per_1000_d2=0.0, scratches_per_1000_d2=0.0)
    look.update(changes)
    return check_look(look)


def _level(photo, look, value):
    """Image counts of a level given in units of the background."""
    return value * look["background_level"] * (2 ** look["bit_depth"] - 1)


def _across_profile(photo, rod):
    """Image column through the middle of a horizontal rod: (rows' offsets from the axis in D, counts)."""
    col = int(round(rod["x_px"]))
    rows = np.arange(int(rod["y_px"] - rod["diameter_px"]), int(rod["y_px"] + rod["diameter_px"]) + 1)
    return (rows - rod["y_px"]) / rod["diameter_px"], photo.image[rows, col].astype(float)


def test_a_draw_is_reproducible_from_its_seed_and_json_able():
    for seed in (0, 7, 123):
        look = draw_look(seed)
        assert look == draw_look(seed)
        assert json.loads(json.dumps(look)) == look
        assert check_look(look) == look
    assert draw_look(1) != draw_look(2)
    assert draw_look(5, "silhouette")["look_class"] == "silhouette"
    assert draw_look(9, draw_look(9)["look_class"]) == draw_look(9)


def test_draws_cover_every_class_and_framing_within_the_family():
    looks = [draw_look(seed) for seed in DRAW_SEEDS]
    assert {look["look_class"] for look in looks} == set(LOOK_CLASSES)
    assert {look["framing"] for look in looks} == set(FRAMINGS)
    assert {look["bit_depth"] for look in looks} == {8, 16}
    for look in looks:
        assert 0.2 <= look["background_level"] <= 0.9
        assert 0.0 <= look["blur_sigma_d"] <= 0.35 and abs(look["rotation_deg"]) <= 5.0
        assert look["gradient"] <= 0.6 and look["jpeg_quality"] in (None, *range(60, 101))
        body, line = rod_profiles(look)
        if look["look_class"] == "line":
            assert 0.1 <= look["body_level"] <= 0.9 and 0.1 <= look["line_fwhm_d"] <= 0.5
            assert body[0] + 0.15 <= body[0] + line[0] <= 2.0
        elif look["look_class"] == "silhouette":
            assert body.max() <= 1.0 and body[0] <= 0.08 and not line.any()
        elif look["look_class"] == "front_lit":
            assert body[0] >= 1.8 and look["background_level"] <= 0.35
        else:
            assert body[0] <= 0.7 and line[0] <= 0.15
    no_line = [look for look in looks if look["look_class"] == "body" and not rod_profiles(look)[1].any()]
    assert no_line, "the body class also draws rods with no line at all"


def test_the_photo_shows_the_drawn_background_line_peak_and_line_width():
    look = _plain_look("line", body_level=0.4, rim_level=0.4, rim_width_r=0.0, edge_softness_r=0.0,
                       line_peak=1.5, line_fwhm_d=0.3, line_end_fade_d=0.0, background_level=0.5)
    photo = render_look_photo(_rods([20.0], 10.0, 0.0), 20.0, look, box_width_d=40.0)
    clear_col, clear_row = (int(round(float(v))) for v in photo.frame.pile_to_pixel_xy(5.0, 14.0))
    assert abs(photo.image[clear_row, clear_col] - _level(photo, look, 1.0)) <= 1
    offset_d, counts = _across_profile(photo, photo.truth.iloc[0])
    body = _level(photo, look, 0.4)
    excess = counts - body
    sigma_d = 0.3 / 2.3548
    sub_d = offset_d[:, None] + (np.arange(64)[None, :] + 0.5) / 64 / 20.0 - 0.5 / 20.0  # each pixel, 64 samples
    expected = _level(photo, look, 1.1) * np.exp(-0.5 * (sub_d / sigma_d) ** 2).mean(axis=1)
    within = np.abs(offset_d) < 0.42  # pixels wholly inside the rod
    assert np.abs(excess - expected)[within].max() <= 0.005 * _level(photo, look, 1.1)
    offset_d, excess = offset_d[within], excess[within]
    half = 0.5 * excess.max()
    above = np.flatnonzero(excess >= half)
    lo, hi = above[0], above[-1]
    left = offset_d[lo - 1] + (half - excess[lo - 1]) / (excess[lo] - excess[lo - 1]) * (offset_d[lo] - offset_d[lo - 1])
    right = offset_d[hi] + (excess[hi] - half) / (excess[hi] - excess[hi + 1]) * (offset_d[hi + 1] - offset_d[hi])
    assert right - left == pytest.approx(0.3, abs=0.02)


@pytest.mark.parametrize("look_class, body_level, lighter", [("silhouette", 0.03, False), ("front_lit", 2.5, True),
                                                              ("body", 0.3, False)])
def test_rods_have_the_drawn_polarity_and_body_level(look_class, body_level, lighter):
    look = _plain_look(look_class, body_level=body_level, rim_level=body_level, rim_width_r=0.0, shading=0.0,
                       edge_softness_r=0.0, line_peak=0.0)
    photo = render_look_photo(_rods([20.0], 10.0, 0.0), 10.0, look, box_width_d=40.0)
    rod = photo.truth.iloc[0]
    centre = float(photo.image[int(round(rod["y_px"])), int(round(rod["x_px"]))])
    background = _level(photo, look, 1.0)
    assert centre == pytest.approx(_level(photo, look, body_level), abs=1.0)
    assert (centre > background) == lighter


def test_the_line_fades_at_the_cut_ends_only_when_the_look_says_so():
    near_end = {}
    for fade_d in (0.0, 1.0):
        look = _plain_look("line", body_level=0.3, rim_level=0.3, rim_width_r=0.0, edge_softness_r=0.0,
                           line_peak=1.2, line_fwhm_d=0.4, line_end_fade_d=fade_d)
        photo = render_look_photo(_rods([20.0], 10.0, 0.0), 20.0, look, box_width_d=40.0)
        rod = photo.truth.iloc[0]
        tip_col = int(round(rod["x_px"] + 0.5 * rod["length_px"] - 0.15 * rod["diameter_px"]))
        level = photo.image[int(round(rod["y_px"])), tip_col] / _level(photo, look, 1.0)
        near_end[fade_d] = level
    assert near_end[0.0] == pytest.approx(1.2, rel=0.03)
    assert near_end[1.0] < 0.4


def test_the_truth_maps_back_to_the_pile_and_the_angle_includes_the_camera_turn():
    table = _grid_rods(3)
    look = _plain_look("line", rotation_deg=3.5)
    photo = render_look_photo(table, 5.0, look, box_width_d=60.0)
    assert len(photo.truth) == len(table)
    back = photo.frame.add_pile_columns(photo.truth)
    np.testing.assert_allclose(back[["x", "y"]], table[["x", "y"]], atol=1e-9)
    turned = (photo.truth["angle_pile_deg"] + 3.5 - photo.truth["angle_deg"] + 90.0) % 180.0 - 90.0
    np.testing.assert_allclose(turned, 0.0, atol=1e-9)


@pytest.mark.parametrize("framing, shown", [("inside", (False, False, False)), ("partial", (True, False, True)),
                                            ("partial", (False, True, False))])
def test_a_window_holds_exactly_the_rods_whose_centre_is_in_it_in_its_pixel_coordinates(framing, shown):
    table = _grid_rods(5, n_side=8)
    keys = ("show_left_wall", "show_right_wall", "show_floor")
    look = _plain_look("silhouette", rotation_deg=-2.0, framing=framing, window_width_frac=0.5,
                       window_height_frac=0.5, window_x_frac=0.3, window_y_frac=0.6, **dict(zip(keys, shown)))
    crop = render_look_photo(table, 5.0, look, box_width_d=80.0)
    full = render_look_photo(table, 5.0, {**look, "framing": "cell", **dict.fromkeys(keys, True)}, box_width_d=80.0)
    row0, col0, rows, cols = crop.meta["window_px"]
    assert crop.image.shape == (rows, cols) and 0 < len(crop.truth) < len(table)
    # the window is the same block of the whole view, pixel for pixel
    assert np.abs(crop.image.astype(int) - full.image[row0:row0 + rows, col0:col0 + cols].astype(int)).max() <= 1
    x_px, y_px = full.truth["x_px"] - col0, full.truth["y_px"] - row0
    inside = (x_px >= -0.5) & (x_px < cols - 0.5) & (y_px >= -0.5) & (y_px < rows - 0.5)
    expected = full.truth[inside].reset_index(drop=True)
    np.testing.assert_allclose(crop.truth["x_px"], expected["x_px"] - col0, atol=1e-9)
    np.testing.assert_allclose(crop.truth["y_px"], expected["y_px"] - row0, atol=1e-9)
    np.testing.assert_array_equal(crop.truth[["x", "y", "angle_deg"]], expected[["x", "y", "angle_deg"]])
    walls = crop.meta["walls_in_frame"]
    assert (walls["left_wall"], walls["right_wall"], walls["floor"]) == shown


@pytest.mark.parametrize("bit_depth", [8, 16])
def test_poisson_noise_has_the_drawn_level_on_the_clear_background(bit_depth):
    look = _plain_look("silhouette", photon_noise=0.04, bit_depth=bit_depth, background_level=0.6)
    photo = render_look_photo(_rods([2.0], 3.0, 90.0, length=2.0), 8.0, look, box_width_d=60.0)
    assert photo.image.dtype == (np.uint8 if bit_depth == 8 else np.uint16)
    top, bottom = (int(round(float(photo.frame.pile_to_pixel_xy(0, y)[1]))) for y in (8.0, 3.5))
    clear = photo.image[top:bottom, int(photo.frame.pile_to_pixel_xy(10.0, 0)[0]):int(photo.frame.pile_to_pixel_xy(50.0, 0)[0])]
    background = _level(photo, look, 1.0)
    assert clear.mean() == pytest.approx(background, rel=0.01)
    assert clear.std() == pytest.approx(0.04 * background, rel=0.06)


def test_blemishes_are_drawn_from_the_look_seed():
    look = _plain_look("line", dust_per_1000_d2=20.0, dust_contrast_max=0.5, scratches_per_1000_d2=2.0,
                       scratch_contrast_max=0.3)
    table = _grid_rods(2)
    first, again = (render_look_photo(table, 5.0, look, box_width_d=60.0) for _ in range(2))
    clean = render_look_photo(table, 5.0, {**look, "dust_per_1000_d2": 0.0, "scratches_per_1000_d2": 0.0},
                              box_width_d=60.0)
    assert np.array_equal(first.image, again.image)
    assert (first.image != clean.image).sum() > 50


@pytest.mark.parametrize("change, message", [
    ({"blur_sigma_d": 5.0}, "blur_sigma_d"),
    ({"look_class": "glass"}, "look_class"),
    ({"bit_depth": 16, "jpeg_quality": 90}, "jpeg_quality"),
    ({"framing": "inside"}, "framing"),
    ({"photon_noise": "high"}, "photon_noise"),
    ({"seed": -3}, "seed"),
    ({"extra": 1}, "unknown"),
])
def test_bad_looks_give_an_input_error_naming_the_parameter(change, message):
    with pytest.raises(InputError, match=message):
        check_look({**draw_look(4, "line"), "framing": "cell", "show_left_wall": True, "show_right_wall": True,
                                               "show_floor": True, "bit_depth": 8, **change})


def test_bad_draws_and_scales_give_an_input_error():
    with pytest.raises(InputError, match="seed"):
        draw_look(-1)
    with pytest.raises(InputError, match="look class"):
        draw_look(1, "glass")
    with pytest.raises(InputError, match="px_per_d"):
        render_look_photo(_rods([5.0], 2.0, 0.0), 1.0, draw_look(1))
    missing = draw_look(1)
    del missing["line_peak"]
    with pytest.raises(InputError, match="line_peak"):
        render_look_photo(_rods([5.0], 2.0, 0.0), 5.0, missing)


def test_cli_draws_the_look_and_records_it(tmp_path):
    from rodsim.cli_common import run_cli
    from rodsim.rodtable import write_rod_table

    write_rod_table(_grid_rods(1), tmp_path / "pile.csv")
    out = tmp_path / "photo.png"
    argv = ["render", str(tmp_path / "pile.csv"), "--look", "random", "--look-seed", "11", "--no-progress",
            "--box-width-d", "60", "--out", str(out)]
    assert run_cli("rodsim", "test", "rodsim.commands", argv) == 0
    meta = json.loads((tmp_path / "photo.render.json").read_text())
    assert meta["look"] == draw_look(11)
    truth = pd.read_csv(tmp_path / "photo.truth.csv")
    assert len(truth) == meta["n_rods"]
    assert run_cli("rodsim", "test", "rodsim.commands", argv + ["--blur-d", "0.1"]) == 2


def test_drawn_framings_show_exactly_the_walls_they_name_even_turned_5_degrees():
    table = _grid_rods(7, n_side=8)
    checked = 0
    for seed in range(80):
        look = draw_look(seed)
        if look["framing"] == "cell":
            continue
        look = check_look({**look, "rotation_deg": 5.0 if seed % 2 else -5.0})
        walls = render_look_photo(table, 3.0, look, box_width_d=80.0).meta["walls_in_frame"]
        assert (walls["left_wall"], walls["right_wall"], walls["floor"]) == \
            (look["show_left_wall"], look["show_right_wall"], look["show_floor"]), seed
        checked += 1
    assert checked >= 30


def test_every_draw_passes_the_looks_own_checks():
    """draw_look validates what it draws: no seed may give a look its own check refuses (seed
    20091 drew a front-lit line peak of 5.2 background levels against a bound of 5)."""
    for seed in range(20_000, 23_000):
        draw_look(seed)
