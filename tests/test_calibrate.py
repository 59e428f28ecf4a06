"""Calibration of the rod size from the photo (rodvision.calibrate), on rendered settled piles."""

import numpy as np
import pytest

from rodsim.pile import build_pile
from rodsim.render import CONDITIONS, render_photo
from rodvision import calibrate
from rodvision.calibrate import estimate_rod_size_px
from rodvision.pile_region import find_cell, mirror_outside_cell


def _photo_in_cell(alpha, n_rods, px_per_d, condition, seed=1):
    """A settled pile (box 4 L wide) rendered as ``rodvision analyze`` hands it to the calibration:
    the photo scaled to [0, 1] with the outside of the cell mirrored in, and the cell's mask."""
    pile = build_pile(alpha, seed, width_d=4.0 * alpha, n_rods=n_rods)
    photo = render_photo(pile.table, px_per_d, box_width_d=pile.meta["box_width"], seed=seed, **CONDITIONS[condition])
    image = photo.image.astype(np.float64) / np.iinfo(photo.image.dtype).max
    cell = find_cell(image)
    return mirror_outside_cell(image, cell), cell.interior_mask()


def test_clean_thin_rods_are_measured_beside_their_bright_lines_not_in_the_gaps():
    # On a clean photo at 5 px/D the dark-body look finds many more "rods" than there are (in the
    # gaps between rods); the width measured beside those (1.7 px) was once taken for D.
    px_per_d, alpha = 5.0, 20.0
    image, mask = _photo_in_cell(alpha, 120, px_per_d, "clean")
    diameter_px, length_px, info = estimate_rod_size_px(image, mask)
    assert diameter_px == pytest.approx(px_per_d, rel=0.05)
    assert length_px == pytest.approx(alpha * px_per_d, rel=0.03)
    assert info["diameter"]["source"] == "auto"


def test_thin_rods_in_bundles_calibrate_to_one_rod_on_a_hard_photo():
    # On this hard 5 px/D photo four trials of the coarse search measure bundles of rods about
    # 11.5 px wide, on 43 long lines in all; three measure the rods' own 5.1 px, on 126. The
    # rods' width wins when the support of a width counts the lines, not the trials (D was once
    # taken as 12.3 px, and detect_accuracy's F1 on this photo was 0.12).
    px_per_d = 5.0
    image, mask = _photo_in_cell(20.0, 80, px_per_d, "hard", seed=4)
    diameter_px, _, info = estimate_rod_size_px(image, mask)
    assert info["coarse_diameter_px"] == pytest.approx(px_per_d, rel=0.1)
    assert diameter_px == pytest.approx(px_per_d, rel=0.06)


def test_long_rods_are_measured_on_a_window_that_holds_enough_of_them():
    # At alpha 40 a rod is 200 px long at 5 px/D, so the coarse search's 40 D windows hold only
    # about 20-35 long lines, most cut by the window's edges, and their widths measure whatever
    # few bundles they hold (D was once taken as 1.75 px here). A window that holds too few long
    # lines, long for it, is doubled until it holds enough.
    px_per_d, alpha = 5.0, 40.0
    image, mask = _photo_in_cell(alpha, 120, px_per_d, "typical")
    diameter_px, length_px, info = estimate_rod_size_px(image, mask)
    assert info["coarse_diameter_px"] == pytest.approx(px_per_d, rel=0.1)
    assert diameter_px == pytest.approx(px_per_d, rel=0.06)
    assert length_px == pytest.approx(alpha * px_per_d, rel=0.03)


def test_rods_longer_than_a_third_of_the_sample_window_are_measured_whole():
    # At alpha 100 and 5 px/D a rod is 500 px long, half the 1024 px sample window: most rods
    # there are cut by its edges and the mode of the lines' lengths was once 480.6 px. Where the
    # first estimate is more than a third of the window, the lines are found again on a window
    # three lengths wide.
    px_per_d, alpha = 5.0, 100.0
    image, mask = _photo_in_cell(alpha, 60, px_per_d, "typical")
    diameter_px, length_px, _ = estimate_rod_size_px(image, mask)
    assert diameter_px == pytest.approx(px_per_d, rel=0.06)
    assert length_px == pytest.approx(alpha * px_per_d, rel=0.02)


def test_wide_rods_rims_are_not_taken_for_thin_rods_when_the_winning_trial_saw_few_lines():
    # On this typical 8 px/D photo the trial that measured the rods' 8.2 px found 45 long lines
    # (its neighbours measuring the same width 72, 27, 103 and 51); the smallest trial took the
    # rods' rims for 152 rods 2.8 px wide, more than three times 45, and D was once taken as
    # 2.78 px (detect_accuracy --full: F1 on this photo 0.757, Q error -0.094). Each guess is
    # weighed by the most lines that one trial measuring its width found (103 against 152).
    px_per_d, alpha = 8.0, 20.0
    image, mask = _photo_in_cell(alpha, 250, px_per_d, "typical", seed=2)
    diameter_px, length_px, info = estimate_rod_size_px(image, mask)
    assert info["coarse_diameter_px"] == pytest.approx(px_per_d, rel=0.1)
    assert diameter_px == pytest.approx(px_per_d, rel=0.03)
    assert length_px == pytest.approx(alpha * px_per_d, rel=0.02)


def test_thin_rods_in_bundles_are_not_taken_for_rods_when_no_trial_of_the_lines_agrees(monkeypatch):
    # The coarse trials (trial D, long lines found, width measured beside them; px) of a typical
    # 3 px/D photo of alpha-40 rods lying in bundles of three (detect_accuracy --full, seed 1, a
    # pile settled before c1011fd's faster settling). No trial of the bright-line look measures
    # its own width: five measure the bundles' 9.3 px (93 long lines in all), two 4.7 px (81),
    # and D was once taken as 7.83 px, L 126 px (the photo's F1 near 0). A guess that rests on
    # support alone is no guess; the dark bodies measure the rods' own 3.3 px.
    trials = {
        "lines": [(2.5, 47, 4.62), (3.25, 34, 4.70), (4.23, 13, 9.32), (5.49, 35, 9.45),
                  (7.14, 18, 9.32), (9.28, 12, 9.24), (12.07, 15, 8.86)],
        "bodies": [(2.5, 85, 4.61), (3.25, 34, 4.70), (4.23, 43, 3.32), (5.49, 137, 3.27),
                   (7.14, 59, 3.33), (9.28, 12, 9.24), (12.07, 15, 8.86)],
    }
    monkeypatch.setattr(calibrate, "coarse_trials", lambda image, mask=None: trials)
    assert calibrate.coarse_diameter_px(np.ones((64, 64))) == pytest.approx(3.27)


def test_rims_are_not_taken_for_rods_when_the_lines_measure_thin_rods():
    # On this clean 5 px/D photo the bright lines' trials measure the rods' 5.0 px (at trials of
    # 2.5, 3.25 and 7.1 px, on 97 long lines at most); the dark bodies' smallest trials measure
    # 1.5 px on 147 lines: the rims, three times thinner than the rods. The bodies' guess was
    # once taken whenever the lines' was under 6.5 px, and D came out 1.67 px (detect_accuracy
    # --full: F1 on this photo 0.78). A bodies' guess under half the lines' must rest on more
    # than three times as many lines, whatever the lines' guess.
    px_per_d, alpha = 5.0, 12.0
    image, mask = _photo_in_cell(alpha, 250, px_per_d, "clean", seed=1)
    diameter_px, length_px, info = estimate_rod_size_px(image, mask)
    assert info["coarse_diameter_px"] == pytest.approx(px_per_d, rel=0.1)
    assert diameter_px == pytest.approx(px_per_d, rel=0.03)
    assert length_px == pytest.approx(alpha * px_per_d, rel=0.02)
