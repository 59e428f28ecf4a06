"""Calibrated D and L on photos drawn with plain numpy (no rodsim optics), across look kinds:
rods in bundles of touching rods, whose widths and spacings the calibration reads."""

import numpy as np
import pytest

import silhouettes
from artificial import draw_photo, random_rods
from rodvision.detection.calibrate import estimate_rod_size_px
from rodvision.detection.look import is_front_lit, working_image
from rodvision.detection.silhouette import comb_step_px

#: Looks of tests/artificial.py: a clear line, a faint line on soft (blurred) rods, a plain dark
#: body, and that body front-lit (rods lighter than a dark background).
LOOKS = {
    "line": dict(line_fwhm_d=0.25, line_peak=0.6, body=0.3, blur_d=0.15),
    "faint line, blurred": dict(line_fwhm_d=0.3, line_peak=0.15, body=0.4, blur_d=0.3),
    "body": dict(line_peak=0.0, body=0.3, blur_d=0.15),
    "front_lit": dict(line_peak=0.0, body=0.3, blur_d=0.15, front_lit=True),
}


def _calibrated(image):
    """D and L as detect_rods calibrates them: on the photo turned over where it is front-lit."""
    diameter_px, length_px, _ = estimate_rod_size_px(working_image(image, is_front_lit(image)))
    return diameter_px, length_px


@pytest.mark.parametrize("px_per_d", [5.0, 8.0])
@pytest.mark.parametrize("look", LOOKS.values(), ids=LOOKS.keys())
def test_rods_in_bundles_are_sized_on_every_look(look, px_per_d):
    # About 110 rods of alpha 10 in bundles of 1 to 4 touching rods: D within 2.5 % (measured
    # -0.5 % to +2.3 %), L within 1 % (measured -0.3 % to +0.4 %).
    shape = (int(60 * px_per_d),) * 2
    truth = random_rods(160, shape, diameter_px=px_per_d, length_px=10 * px_per_d, seed=3, bundle_max=4)
    diameter_px, length_px = _calibrated(draw_photo(truth, shape, seed=4, **look))
    assert diameter_px == pytest.approx(px_per_d, rel=0.025)
    assert length_px == pytest.approx(10 * px_per_d, rel=0.01)


@pytest.mark.parametrize("px_per_d", [5.0, 8.0])
@pytest.mark.parametrize("max_bundle", [1, 5])
def test_opaque_rods_and_their_bundles_are_sized(max_bundle, px_per_d):
    # Opaque silhouettes, alone or in bundles of up to 5 that show no boundary between their
    # rods (a bundle is not taken for one wide rod): D and L within 0.5 % (measured 0.3 % at most).
    shape = (int(64 * px_per_d),) * 2
    truth = silhouettes.scene(7, px_per_d, 10, shape=shape, n_groups=14, max_bundle=max_bundle)
    diameter_px, length_px = _calibrated(silhouettes.draw(truth, shape, blur_d=0.15, seed=2))
    assert diameter_px == pytest.approx(px_per_d, rel=0.005)
    assert length_px == pytest.approx(10 * px_per_d, rel=0.005)


def test_the_comb_of_bundle_widths_steps_by_the_diameter():
    # Bands of 1 to 4 rods 6 px wide, each narrowed by 1.1 px (soft rims) and scattered by
    # 0.1 px; singles the most common. The comb's step is D, not the singles' 4.9 px.
    rng = np.random.default_rng(0)
    k = np.repeat([1, 2, 3, 4], [60, 25, 10, 5])
    values = 6.0 * k - 1.1 + rng.normal(0.0, 0.1, k.size)
    diameter_px, _, n_used = comb_step_px(values, np.ones_like(values), 4.9)
    assert diameter_px == pytest.approx(6.0, abs=0.05)
    assert n_used == k.size


def test_a_comb_needs_bundles():
    # Single rods only: no step to measure.
    values = np.random.default_rng(1).normal(4.9, 0.1, 50)
    assert comb_step_px(values, np.ones_like(values), 4.9) is None
