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


# Settled piles whose calibration once went wrong, as (px/D, alpha, rods, condition, seed) and the
# relative tolerances on the coarse guess, D and L (None: not checked):
CASES = {
    # clean 5 px/D: the dark-body look finds many more "rods" than there are (in the gaps
    # between rods); the width measured beside those (1.7 px) was once taken for D.
    "gaps of clean thin rods": ((5.0, 20.0, 120, "clean", 1), (None, 0.05, 0.03)),
    # hard 5 px/D: four coarse trials measure bundles of rods about 11.5 px wide, on 43 long
    # lines in all; three measure the rods' own 5.1 px, on 126. The rods' width wins when the
    # support of a width counts the lines, not the trials (D was once 12.3 px, F1 0.12).
    "bundles on a hard photo": ((5.0, 20.0, 80, "hard", 4), (0.1, 0.06, None)),
    # alpha 40 at 5 px/D: a rod is 200 px long, so the coarse search's 40 D windows hold only
    # about 20-35 long lines, most cut by the window's edges (D was once 1.75 px). A window that
    # holds too few long lines, long for it, is doubled until it holds enough.
    "long rods, small windows": ((5.0, 40.0, 120, "typical", 1), (0.1, 0.06, 0.03)),
    # alpha 100 at 5 px/D: a rod is 500 px long, half the 1024 px sample window, and the mode
    # of the lines' lengths was once 480.6 px. Where the first estimate is more than a third of
    # the window, the lines are found again on a window three lengths wide.
    "rods longer than a third of the window": ((5.0, 100.0, 60, "typical", 1), (None, 0.06, 0.02)),
    # typical 8 px/D: the trial that measured the rods' 8.2 px found 45 long lines (its
    # neighbours measuring the same width 72, 27, 103 and 51); the smallest trial took the rims
    # for 152 rods 2.8 px wide, more than three times 45 (D was once 2.78 px, F1 0.757). Each
    # guess is weighed by the most lines that one trial measuring its width found (103).
    "rims of wide rods": ((8.0, 20.0, 250, "typical", 2), (0.1, 0.03, 0.02)),
    # clean 5 px/D: the bright lines' trials measure the rods' 5.0 px (97 long lines at most),
    # the bodies' smallest trials the rims' 1.5 px on 147. The bodies' guess was once taken
    # whenever the lines' was under 6.5 px (D 1.67 px, F1 0.78). A bodies' guess under half the
    # lines' must rest on more than three times as many lines, whatever the lines' guess.
    "rims of thin rods": ((5.0, 12.0, 250, "clean", 1), (0.1, 0.03, 0.02)),
}


@pytest.mark.parametrize("pile, tolerances", CASES.values(), ids=CASES.keys())
def test_rod_size_is_calibrated_where_it_once_went_wrong(pile, tolerances):
    px_per_d, alpha, n_rods, condition, seed = pile
    coarse_rel, diameter_rel, length_rel = tolerances
    image, mask = _photo_in_cell(alpha, n_rods, px_per_d, condition, seed=seed)
    diameter_px, length_px, info = estimate_rod_size_px(image, mask)
    assert info["diameter"]["source"] == "auto"
    assert diameter_px == pytest.approx(px_per_d, rel=diameter_rel)
    if coarse_rel is not None:
        assert info["coarse_diameter_px"] == pytest.approx(px_per_d, rel=coarse_rel)
    if length_rel is not None:
        assert length_px == pytest.approx(alpha * px_per_d, rel=length_rel)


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
