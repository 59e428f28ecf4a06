"""Calibration of the rod size from the photo (rodvision.detection.calibrate), on rendered settled piles."""

import numpy as np
import pandas as pd
import pytest

from rodsim.pile import build_pile
from rodsim.render import CONDITIONS, render_photo
from rodsim.rodtable import normalize_angle_deg
from rodvision.detection import calibrate
from rodvision.detection.calibrate import estimate_rod_size_px
from rodvision.detection.pile_region import find_cell, mirror_outside_cell
from rodvision.detection.silhouette import band_diameter_px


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
    # clean 3 px/D, alpha 40: rods lie side by side, many in bundles of three. The bright lines'
    # trials measure the bundles' 9.3 px (agreeing with themselves, 43 long lines at most), the
    # bodies' small trials the rods' own 3.15 px on 118, under three times as many: D was once
    # 9.27 px (F1 0.17). The rods' lines have their nearest neighbour one width to the side, the
    # bundles' seldom.
    "rods side by side, in bundles": ((3.0, 40.0, 250, "clean", 1), (0.1, 0.06, 0.03)),
    # clean 3 px/D, alpha 30: rods touching a neighbour measure 4.85 px at the smallest trials
    # (a side climbing towards the neighbour's bright line), 3.26 px at the 4.23 px trial; the
    # 7.14 px trial measured 6.25 px, agreeing with itself, and was taken (D 9.25 px, F1 0.16).
    # 43 lines lie side by side 3.26 px apart, 19 6.25 px apart. (Rods 3 px wide measure 3.1 to
    # 3.3 px, the blur widening them.)
    "rods side by side, wider chance agreement": ((3.0, 30.0, 250, "clean", 3), (0.1, 0.1, 0.03)),
    # hard 5 px/D, alpha 12: the lines on the weak bright line stop 2-3 px short of each tip,
    # those on the dark bodies run 1-2 px past it; the mode of the lines' lengths fell between
    # (L was once 54.3 px, and 55.3 px on the bundled hard sample photo: its rods 8 % short).
    "lines short of the tips, and past them": ((5.0, 12.0, 250, "hard", 2), (None, 0.06, 0.02)),
    # clean 3 px/D, alpha 8: the lines stop short of the tips (L was once 21.6 px).
    "short thin rods": ((3.0, 8.0, 250, "clean", 1), (None, 0.1, 0.02)),
    # typical 12 px/D: the bands are the rims (5.0 px); closed over them, the darkness shows the
    # rods' 12.1 px, but the closing drew thin bands of its own along the mask's edge, which
    # outnumbered them (D was once 5.0 px, F1 0.56): the closing is measured inside the mask
    # shrunk by its kernel. Measured D +0.2 %, L +0.2 %.
    "rims of wide rods beside the walls": ((12.0, 12.0, 300, "typical", 1), (None, 0.01, 0.01)),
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


def test_the_bands_as_they_show_are_the_rims_until_joined():
    # typical 12 px/D: the rods' dark rims beside their bright line are the straight bands; the
    # rims' closing joins each rod's two into one band D wide
    image, mask = _photo_in_cell(12.0, 300, 12.0, "typical")
    rims_px, _, n_rims = band_diameter_px(image, mask, join_rims=False)
    rods_px, _, n_rods = band_diameter_px(image, mask)
    assert rods_px == pytest.approx(12.0, rel=0.02)
    assert rims_px == pytest.approx(5.0, rel=0.1)  # each rim about 0.4 D wide
    assert n_rims > 2 * n_rods


def test_lines_beside_each_other_are_measured_across():
    # Three parallel lines 3 px apart, overlapping along (the third shifted by a third of its
    # length); one crossing them; one in line with the first but beyond its end; one turned by
    # 4 deg, 34 px below the third. Each line's nearest neighbour beside it is measured across
    # its own axis, in pixels.
    lines = pd.DataFrame({
        "x_px": [50.0, 50.0, 60.0, 50.0, 110.0, 50.0],
        "y_px": [50.0, 53.0, 56.0, 50.0, 50.0, 90.0],
        "angle_deg": [0.0, 0.0, 180.0, 90.0, 0.0, 4.0],
        "length_px": [30.0, 30.0, 30.0, 30.0, 30.0, 30.0],
    })
    nearest_px = calibrate._nearest_beside_px(lines)
    assert nearest_px[:3] == pytest.approx([3.0, 3.0, 3.0])
    assert np.isinf(nearest_px[3])  # crossing, not beside
    assert np.isinf(nearest_px[4])  # beyond the first's end, along it
    turn = np.deg2rad(4.0)
    assert nearest_px[5] == pytest.approx(34.0 * np.cos(turn) - 10.0 * np.sin(turn))


@pytest.mark.parametrize("px_per_d, blur_d", [(5.0, 0.3), (8.0, 0.6), (20.0, 0.6), (12.0, 0.0)])
def test_blur_does_not_widen_the_measured_diameter(px_per_d, blur_d):
    # 48 rods apart from each other, measured beside their true lines: blur 0.6 D pushes the
    # steepest climb beside a rod outward (D measured 17-19 % too wide at any scale, 5 % at
    # 5 px/D and blur 0.3 D); the fitted cross-section takes the push off.
    rng = np.random.default_rng(0)
    rods = pd.DataFrame({
        "x": np.repeat(3.0 + 4.0 * np.arange(8), 6) + rng.uniform(-0.3, 0.3, 48),
        "y": np.tile(2.0 + 14.0 * np.arange(6), 8) + rng.uniform(0.0, 0.3, 48),
        "angle_deg": normalize_angle_deg(90.0 + rng.uniform(-20.0, 20.0, 48)),
        "length": 10.0, "diameter": 1.0,
    })
    photo = render_photo(rods, px_per_d, box_width_d=34.0, blur_d=blur_d, seed=1)
    image = photo.image.astype(np.float64) / np.iinfo(photo.image.dtype).max
    diameter_px = calibrate.diameter_from_edges(image, photo.truth, px_per_d, deblur=True)[0]
    assert diameter_px == pytest.approx(px_per_d, rel=0.02)


def test_lengths_are_measured_from_tip_to_tip_of_free_rods():
    # Four rods 10 D long at 6 px/D: one alone, seen on a line 1 D short of each tip; one alone,
    # turned by 30 deg, on a line 0.5 D past each tip; two end to end, touching at their tips,
    # on their own lines. The lone rods measure their length between their tips; the two
    # touching rods have a tip that does not climb back to the background, and give nothing.
    px_per_d, length_d = 6.0, 10.0
    rods = pd.DataFrame({"x": [10.0, 25.0, 9.0, 19.0], "y": [5.0, 8.0, 16.0, 16.0],
                         "angle_deg": [0.0, 30.0, 0.0, 0.0], "length": length_d, "diameter": 1.0})
    photo = render_photo(rods, px_per_d, box_width_d=35.0, **CONDITIONS["typical"], seed=1)
    image = photo.image.astype(np.float64) / np.iinfo(photo.image.dtype).max
    lines = photo.truth[["x_px", "y_px", "angle_deg", "length_px"]].copy()
    lines["length_px"] += np.array([-2.0, 1.0, 0.0, 0.0]) * px_per_d
    seen = calibrate._edge_profile_image(image.astype(np.float32), px_per_d)
    lengths_px = calibrate.tip_to_tip_px(seen, lines, px_per_d)
    assert lengths_px == pytest.approx([length_d * px_per_d] * 2, abs=0.5)
