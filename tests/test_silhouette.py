"""The silhouette detector (opaque rods, no axial line) on photos drawn without rodsim's optics
(tests/silhouettes.py) and on rodsim.render photos with no bright line."""

import functools

import cv2
import numpy as np
import pytest

import silhouettes
from rodsim.errors import InputError
from rodsim.pile import build_pile
from rodsim.render import render_photo
from rodvision.detection.matching import detection_scores, match_rods
from rodvision.detection.scoring import FOUND_COLUMNS
from rodvision.detection.silhouette import (band_diameter_px, estimate_silhouette_size_px, find_silhouette_rods,
                                            silhouette_length_px)


def _scene_photo(seed, diameter_px, alpha=10.0, max_bundle=4, **look):
    truth = silhouettes.scene(seed, diameter_px, alpha, shape=(int(64 * diameter_px),) * 2, n_groups=12,
                              max_bundle=max_bundle, stagger_d=1.5, n_crossings=2)
    settings = dict(body=0.15, background=0.5, blur_d=0.25, photon_noise=0.02, gradient=0.4, seed=seed)
    settings.update(look)
    return silhouettes.draw(truth, (int(64 * diameter_px),) * 2, **settings), truth


@pytest.mark.parametrize("diameter_px", [3.0, 5.0, 8.0])
def test_bundles_and_crossings_are_found(diameter_px):
    image, truth = _scene_photo(1, diameter_px)
    found = find_silhouette_rods(image, diameter_px, 10.0 * diameter_px)
    assert list(found.columns) == FOUND_COLUMNS
    scores = detection_scores(found, truth)
    assert scores["f1"] >= 0.98  # 27 rods; all found (at most one miss)
    assert scores["angle_rmse_deg"] <= 0.45  # 0.35, 0.23, 0.15 degree at 3, 5, 8 px/D
    assert found["score"].between(0, 1).all()


@pytest.mark.parametrize("background, body", [(0.2, 0.3), (0.9, 0.05)])
def test_background_levels(background, body):
    image, truth = _scene_photo(2, 5.0, background=background, body=body)
    assert detection_scores(find_silhouette_rods(image, 5.0, 50.0), truth)["f1"] >= 0.98


def test_front_lit_rods_inverted():
    # Rods five times brighter than a dark background, inverted as the caller does.
    image, truth = _scene_photo(8, 5.0, body=5.0, background=0.15)
    inverted = 1.0 - image
    assert detection_scores(find_silhouette_rods(inverted, 5.0, 50.0), truth)["f1"] >= 0.98  # 1.000
    d_px, l_px, _ = estimate_silhouette_size_px(inverted)
    assert d_px == pytest.approx(5.0, rel=0.01)  # -0.6 %
    assert l_px == pytest.approx(50.0, rel=0.01)  # +0.3 %


def test_flush_bundle_of_five_is_five_rods():
    rng = np.random.default_rng(3)
    truth = silhouettes.place([silhouettes.bundle(5, 6.0, 60.0)], (160, 160), rng)
    image = silhouettes.draw(truth, (160, 160), blur_d=0.2, photon_noise=0.02, seed=3)
    found = find_silhouette_rods(image, 6.0, 60.0)
    matching = match_rods(found, truth)
    assert len(found) == 5 and matching.n_matched == 5
    assert np.allclose(found["diameter_px"], 6.0, atol=0.1)
    assert np.abs(matching.length_error).max() <= 0.015


def test_staggered_bundles_keep_their_own_lengths():
    rng = np.random.default_rng(4)
    groups = [silhouettes.bundle(k, 5.0, 75.0, 10.0, rng) for k in (2, 3, 6, 10)]
    truth = silhouettes.place(groups, (320, 320), rng)
    image = silhouettes.draw(truth, (320, 320), blur_d=0.2, photon_noise=0.02, seed=4)
    found = find_silhouette_rods(image, 5.0, 75.0)
    matching = match_rods(found, truth)
    assert detection_scores(found, truth, matching)["f1"] >= 0.97  # 21 rods, all found
    assert np.median(np.abs(matching.length_error)) <= 0.005  # 0.0007


@pytest.mark.parametrize("diameter_px", [3.0, 5.0, 8.0])
def test_size_is_estimated(diameter_px):
    image, _ = _scene_photo(5, diameter_px)
    d_px, l_px, info = estimate_silhouette_size_px(image)
    assert d_px == pytest.approx(diameter_px, rel=0.01)  # -0.3, -0.3, -0.2 %
    assert l_px == pytest.approx(10.0 * diameter_px, rel=0.01)  # -0.2, -0.1, -0.2 %
    assert info["diameter"]["source"] == "auto" and info["length"]["value_px"] == l_px


def _pile_photo(alpha, n_rods, seed):
    """A rodsim.render photo (no bright line) of a rodsim pile, and the cell's interior."""
    pile = build_pile(alpha, seed=seed, n_rods=n_rods)
    photo = render_photo(pile.table, 5.0, line_contrast=0.0, blur_d=0.3, photon_noise=0.02, gradient=0.3, seed=seed)
    height, width = photo.image.shape
    rows, cols = np.mgrid[0:height, 0:width]
    x, y = photo.frame.pixel_to_pile_xy(cols.ravel(), rows.ravel())
    cell = photo.meta["cell_d"]
    mask = ((x > cell["x_left"]) & (x < cell["x_right"]) & (y > cell["y_floor"])).reshape(height, width)
    return photo, mask


@pytest.mark.parametrize("alpha, n_rods, min_f1, max_angle_deg", [
    (20.0, 100, 0.99, 0.15),  # measured F1 1.000, angle RMSE 0.113 degree
    (10.0, 150, 0.97, 0.5),  # 0.983, 0.43 degree: dense, many rods touching end to side
])
def test_rodsim_pile_without_line(alpha, n_rods, min_f1, max_angle_deg):
    photo, mask = _pile_photo(alpha, n_rods, 6)
    found = find_silhouette_rods(photo.image, 5.0, alpha * 5.0, mask)
    scores = detection_scores(found, photo.truth)
    assert scores["f1"] >= min_f1
    assert scores["angle_rmse_deg"] <= max_angle_deg
    d_px, l_px, _ = estimate_silhouette_size_px(photo.image, mask)
    assert d_px == pytest.approx(5.0, rel=0.01)  # -0.1, -0.3 %
    assert l_px == pytest.approx(alpha * 5.0, rel=0.01)  # -0.2, -0.7 %


def test_length_of_long_rods_broken_into_many_pieces():
    # A dark-body look of alpha-60 rods at 3 px/D (look seed 509, no benchmark's): the finder
    # breaks many rods into short pieces (the mode by number was 51.7 px); the whole rods'
    # lengths cluster at L, the pieces' spread.
    from rodsim.looks import draw_look, render_look_photo
    from rodvision.detection.look import is_front_lit, working_image
    from rodvision.detection.pile_region import find_cell

    pile = build_pile(60.0, seed=3, n_rods=150, width_d=240.0)
    photo = render_look_photo(pile.table, 3, draw_look(509, "body"), box_width_d=pile.meta["box_width"])
    image = photo.image.astype(float) / np.iinfo(photo.image.dtype).max
    mask = find_cell(image).interior_mask()
    length_px = silhouette_length_px(working_image(image, is_front_lit(image, mask)), 3.0, mask)[0]
    assert length_px == pytest.approx(180.0, rel=0.01)  # 179.7 px


def test_dark_specks_without_straight_edges_raise_input_error():
    # Dark enough to pass for bodies, but no straight edge at all: the one-line error, not a
    # ValueError from sampling the (empty) edges.
    rng = np.random.default_rng(0)
    image = np.full((200, 200), 0.6)
    image[tuple(rng.integers(0, 200, (2, 60)))] = 0.05
    image += 0.002 * rng.standard_normal(image.shape)
    with pytest.raises(InputError, match="too few straight dark bands"):
        band_diameter_px(image)


@pytest.mark.parametrize("kind", ["uniform", "noise", "blobs"])
def test_photo_without_rods_raises(kind):
    rng = np.random.default_rng(7)
    image = np.full((200, 200), 0.6, np.float32)
    if kind == "noise":
        image = image + 0.03 * rng.standard_normal(image.shape).astype(np.float32)
    if kind == "blobs":  # a texture of dark and light blobs about 5 px wide
        blobs = cv2.GaussianBlur(rng.standard_normal(image.shape).astype(np.float32), (0, 0), 5.0)
        image = np.clip(0.5 + 0.3 * blobs / blobs.std(), 0, 1).astype(np.float32)
    with pytest.raises(InputError, match="image"):
        estimate_silhouette_size_px(image)
    if kind != "blobs":  # with the size given, blobs are looked through for rods (a few are found)
        with pytest.raises(InputError, match="image"):
            find_silhouette_rods(image, 5.0, 50.0)


def test_detect_rods_forced_to_silhouettes_calibrates_and_finds_them():
    """``detect_rods(look="silhouette")`` is this module's finder and size estimate, in one call."""
    from rodvision.detection import detect_rods

    image, truth = _scene_photo(3, 5.0)
    detection = detect_rods(image, look="silhouette")
    assert detection.calibration["look"]["kind"] == "silhouette"
    assert detection.diameter_px == pytest.approx(5.0, rel=0.03)
    assert detection.length_px == pytest.approx(50.0, rel=0.03)
    assert detection_scores(detection.rods, truth)["f1"] >= 0.95


def test_the_rods_that_fill_the_dark_area_best_are_kept():
    # A scene of opaque bundles at 8 px/D: with the size given and a pile region, detect_rods
    # ("auto" look) keeps the table that fills the dark area best, here the silhouette finder's.
    from rodvision.detection import detect_rods
    from rodvision.detection.find import best_filling
    from rodvision.detection.silhouette import dark_area, dark_area_agreement

    image, truth = _scene_photo(1, 8.0)
    mask = np.ones(image.shape, bool)
    dark = dark_area(image, 8.0, mask)
    assert dark_area_agreement(truth, dark) >= 0.95  # the true rods fill it (0.96)
    doubled = truth.assign(x_px=truth["x_px"] + 4.0)
    assert dark_area_agreement(doubled, dark) < dark_area_agreement(truth, dark) - 0.1
    assert best_filling([doubled, truth], image, 8.0, mask) is truth
    found = detect_rods(image, diameter_px=8.0, length_px=80.0, mask=mask).rods
    assert detection_scores(found, truth)["f1"] >= 0.98  # 1.000 (0.654 on the lines and bodies alone)



@functools.cache
def _rigid_bundles(alpha):
    """A rigid-engine pile of 200 rods of ``alpha`` in a box 4 L (at least 40 D) wide, aligned in
    bundles (pymunk)."""
    from rodsim.rigid import build_rigid_pile

    return build_rigid_pile(alpha, 3, n_rods=200, width_d=max(4.0 * alpha, 40.0))


@pytest.mark.parametrize("alpha, look_class, px_per_d, look_seed, min_f1", [
    (5.0, "body", 8, 613, 0.78), (5.0, "body", 8, 654, 0.89), (5.0, "body", 8, 667, 0.73),
    (20.0, "front_lit", 5, 603, 0.93), (20.0, "front_lit", 5, 606, 0.92)])
def test_dense_bundles_are_judged_for_polarity_by_their_bands(alpha, look_class, px_per_d, look_seed, min_f1):
    # Drawn looks (no benchmark's seeds) of aligned bundles covering much of the photo: the most
    # common level is the rods', and the blocks' judge took the body looks for front-lit and the
    # front-lit ones for backlit (F1 0.00-0.23 with the size given, D calibrated 1.2-4.6 px). The
    # straight bands tell: measured F1 0.810, 0.913, 0.752, 0.951, 0.940; D within 2.4 %.
    from rodsim.looks import draw_look, render_look_photo
    from rodvision.detection import detect_rods
    from rodvision.detection.look import is_front_lit
    from rodvision.detection.pile_region import find_cell

    pile = _rigid_bundles(alpha)
    photo = render_look_photo(pile.table, px_per_d, draw_look(look_seed, look_class), box_width_d=pile.meta["box_width"])
    image = photo.image.astype(float) / np.iinfo(photo.image.dtype).max
    mask = find_cell(image).interior_mask()
    assert is_front_lit(image, mask) == (look_class == "front_lit")
    found = detect_rods(image, diameter_px=float(px_per_d), length_px=alpha * px_per_d, mask=mask).rods
    assert detection_scores(found, photo.truth)["f1"] >= min_f1
    assert detect_rods(image, mask=mask).diameter_px == pytest.approx(px_per_d, rel=0.03)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_few_opaque_rods_too_few_to_learn_their_look_from_are_found_with_the_size_given(seed):
    # Six rods show too few cross-sections to learn a look from: with nothing learned, the rods
    # are looked for on their dark bodies and as silhouettes too, not only on bright lines.
    from rodvision.detection import detect_rods

    truth = silhouettes.scene(seed, 5.0, 12.0, shape=(300, 300), n_groups=6)
    image = silhouettes.draw(truth, (300, 300))
    detection = detect_rods(image, diameter_px=5.0, length_px=60.0, mask=np.ones(image.shape, bool))
    assert detection.calibration["look"]["source"] == "fixed"
    assert detection_scores(detection.rods, truth)["f1"] == 1.0
