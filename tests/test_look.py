"""The look learned from photos drawn without rodsim (tests/artificial.py), and rods found with it."""

import numpy as np
import pytest

from artificial import draw_photo, random_rods
from rodsim.errors import InputError
from rodvision.detection import detect_rods, detection_scores, learn_look
from rodvision.detection.look import MAX_POLARITY_BLOCKS, POLARITY_BLOCK_PX, is_front_lit


def _photo(px_per_d, seed=21, n_rods=50, bundle_max=2, **look):
    """A photo 40 x 50 D of ``n_rods`` rods 10 D long (in bundles of up to ``bundle_max``), and its truth."""
    shape = (int(40 * px_per_d), int(50 * px_per_d))
    truth = random_rods(n_rods, shape, diameter_px=px_per_d, length_px=10 * px_per_d, seed=seed, bundle_max=bundle_max)
    return draw_photo(truth, shape, seed=seed + 1, **look), truth


@pytest.mark.parametrize("px_per_d", [5.0, 8.0])
@pytest.mark.parametrize("fwhm_d", [0.3, 0.4])
def test_the_line_width_and_levels_are_learned(px_per_d, fwhm_d):
    # Drawn without blur, the line's width is the one drawn but for the pixels (measured
    # 0.323-0.384 D); the body level is 0.3 (measured 0.31-0.39, the illumination's estimate
    # being a little above the background).
    image, _ = _photo(px_per_d, line_fwhm_d=fwhm_d, line_peak=0.5, body=0.3, blur_d=0.0)
    look = learn_look(image, diameter_px=px_per_d)
    assert look.kind == "line" and look.line_shows and not look.front_lit
    assert look.line_fwhm_px / px_per_d == pytest.approx(fwhm_d, rel=0.2)
    assert look.body_level == pytest.approx(0.3, abs=0.1)
    assert 0.25 <= look.line_peak <= 0.55
    assert look.to_dict()["kind"] == "line"


@pytest.mark.parametrize("px_per_d", [5.0, 8.0])
def test_a_dark_body_without_line_and_its_noise_are_learned(px_per_d):
    # Background 0.45 of full scale, 2000 photons at full scale, read noise 0.003: pixel noise
    # 0.034 of the background on it (measured 0.036-0.038).
    image, _ = _photo(px_per_d, line_peak=0.0, body=0.5, blur_d=0.1)
    look = learn_look(image, diameter_px=px_per_d)
    assert look.kind == "body" and not look.line_shows and not look.front_lit
    assert look.body_level == pytest.approx(0.5, abs=0.05)
    assert look.noise == pytest.approx(0.034, rel=0.2)


@pytest.mark.parametrize("px_per_d", [5.0, 8.0])
@pytest.mark.parametrize("front_lit", [False, True])
def test_opaque_rods_are_silhouettes_lit_from_either_side(px_per_d, front_lit):
    image, _ = _photo(px_per_d, line_peak=0.0, body=0.15, blur_d=0.1, front_lit=front_lit)
    look = learn_look(image, diameter_px=px_per_d)
    assert look.front_lit == front_lit
    assert look.kind == "silhouette"
    assert look.body_level < 0.25


@pytest.mark.parametrize("front_lit", [False, True])
def test_the_polarity_of_a_large_photo_is_judged_on_a_sample_of_it(front_lit):
    # The photo tiled 4 x 4 holds 320 blocks, more than is_front_lit judges: the same answer.
    image, _ = _photo(5.0, line_peak=0.0, body=0.15, blur_d=0.1, front_lit=front_lit)
    big = np.tile(image, (4, 4))
    assert (big.shape[0] // POLARITY_BLOCK_PX) * (big.shape[1] // POLARITY_BLOCK_PX) > MAX_POLARITY_BLOCKS
    assert is_front_lit(image) == is_front_lit(big) == front_lit
    inner = np.zeros(big.shape, bool)
    inner[100:-100, 100:-100] = True
    assert is_front_lit(big, inner) == front_lit


@pytest.mark.parametrize("image", [np.full((200, 200), 128, np.uint8),
                                   np.random.default_rng(3).normal(0.5, 0.05, (200, 200)).astype(np.float32)],
                         ids=["uniform", "noise"])
def test_a_photo_without_rods_raises_the_one_line_error(image):
    # No look is learned, never a guess; with the size given the detector then looks with the
    # fixed look, and finds nothing.
    with pytest.raises(InputError, match="no rods seen"):
        learn_look(image, diameter_px=5.0)
    with pytest.raises(InputError, match="no rods|too few rod"):
        learn_look(image)
    with pytest.raises(InputError, match="no rods|too few rod"):
        detect_rods(image)
    detection = detect_rods(image, diameter_px=5.0, length_px=50.0)
    assert detection.rods.empty and detection.calibration["look"]["source"] == "fixed"


@pytest.mark.parametrize("look, floor", [
    (dict(line_fwhm_d=0.3, line_peak=0.5, body=0.3, blur_d=0.15), 0.98),
    (dict(line_fwhm_d=0.3, line_peak=1.5, body=0.3, blur_d=0.15), 0.9),   # the line outshines the background
    (dict(line_peak=0.0, body=0.5, blur_d=0.15), 0.9),
    (dict(line_peak=0.0, body=0.15, blur_d=0.15, front_lit=True), 0.9),
], ids=["line", "bright-line", "body", "front-lit"])
def test_rods_are_found_with_the_look_learned(look, floor):
    image, truth = _photo(8.0, seed=31, n_rods=60, bundle_max=1, **look)
    detection = detect_rods(image, diameter_px=8.0, length_px=80.0)
    assert detection_scores(detection.rods, truth)["f1"] >= floor
    assert detection.calibration["look"]["source"] == "auto"


def test_the_knobs_are_checked():
    image, _ = _photo(5.0, line_peak=0.5)
    with pytest.raises(InputError, match="look"):
        detect_rods(image, diameter_px=5.0, length_px=50.0, look="lines")
    with pytest.raises(InputError, match="min_score"):
        detect_rods(image, diameter_px=5.0, length_px=50.0, min_score=2.0)


def test_a_higher_min_score_keeps_fewer_rods():
    image, _ = _photo(5.0, line_peak=0.3, blur_d=0.25)
    loose = detect_rods(image, diameter_px=5.0, length_px=50.0, min_score=0.0)
    strict = detect_rods(image, diameter_px=5.0, length_px=50.0, min_score=0.8)
    assert len(strict.rods) < len(loose.rods)
    assert (strict.rods["score"] >= 0.8 - 1e-9).all() or strict.rods.empty


def _rods_drawn(shape, n_rods, diameter_px, length_px, rod, background, seed):
    """``n_rods`` rods (overlapping as they fall) of level ``rod`` at random places and angles on
    ``background``, drawn with numpy, with pixel noise 0.01."""
    rng = np.random.default_rng(seed)
    ys, xs = np.mgrid[:shape[0], :shape[1]].astype(np.float64)
    covered = np.zeros(shape, bool)
    for y, x, angle in zip(rng.uniform(0, shape[0], n_rods), rng.uniform(0, shape[1], n_rods), rng.uniform(0, np.pi, n_rods)):
        along = (xs - x) * np.cos(angle) + (ys - y) * np.sin(angle)
        across = -(xs - x) * np.sin(angle) + (ys - y) * np.cos(angle)
        covered |= (np.abs(along) <= length_px / 2) & (np.abs(across) <= diameter_px / 2)
    image = np.where(covered, rod, background) + rng.normal(0.0, 0.01, shape)
    return image.astype(np.float32), covered.mean()


@pytest.mark.parametrize("diameter_px", [3.0, 5.0])
def test_the_polarity_holds_however_densely_the_rods_lie(diameter_px):
    # Dark rods packed densely (most of the photo) on a bright background: the most common level
    # is the rods', yet the background fills the pockets between them; sparse bright rods on a
    # dark background are front-lit.
    shape = (int(40 * diameter_px), int(50 * diameter_px))
    dense, cover = _rods_drawn(shape, 400, diameter_px, 6 * diameter_px, rod=0.1, background=0.8, seed=5)
    assert cover > 0.6
    assert not is_front_lit(dense)
    sparse, cover = _rods_drawn(shape, 25, diameter_px, 6 * diameter_px, rod=0.8, background=0.1, seed=6)
    assert cover < 0.2
    assert is_front_lit(sparse)


@pytest.mark.parametrize("line_peak", [2.2, 2.6])
def test_a_thin_line_as_bright_as_the_background_is_a_line(line_peak):
    # A line 0.1 D wide, its peak above the background before the pixels average it, on dark
    # bodies (0.13): averaged, it reads about as bright as the background, yet the photo beyond
    # the rims is background, not a neighbour's body (a slit's). Measured: kind "line", body
    # 0.13-0.14, F1 1.000 (0.925 at peak 2.6, and kind "body" at 2.2, when judged a slit).
    image, truth = _photo(8.0, n_rods=50, bundle_max=1, line_fwhm_d=0.1, line_peak=line_peak, body=0.13, blur_d=0.05)
    look = learn_look(image, diameter_px=8.0)
    assert look.kind == "line" and look.line_shows
    assert look.body_level == pytest.approx(0.13, abs=0.03)
    found = detect_rods(image, diameter_px=8.0, length_px=80.0, mask=np.ones(image.shape, bool)).rods
    assert detection_scores(found, truth)["f1"] >= 0.98
