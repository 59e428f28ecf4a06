"""Thin rods (3 px/D) in bundles: rods side by side whose bright lines do not show."""

import numpy as np
import pandas as pd

from rodsim.pile import build_pile
from rodsim.render import CONDITIONS, render_photo
from rodvision.analyze import detect_in_photo
from rodvision.detection import detect_rods
from rodvision.detection.scoring import slit_level_cut
from rodvision.detection.matching import detection_scores, match_rods

PX_PER_D = 3.0
ALPHA = 10.0


def _pairs(x_d, angle_deg):
    """Pairs of rods touching side by side, one pair centred at each ``x_d`` (y 8 D)."""
    theta = np.deg2rad(angle_deg)
    side = np.array([-0.5, 0.5])
    x = np.concatenate([centre - side * np.sin(theta) for centre in x_d])
    y = np.concatenate([8.0 + side * np.cos(theta) for _ in x_d])
    return pd.DataFrame({"x": x, "y": y, "angle_deg": angle_deg, "length": ALPHA, "diameter": 1.0})


def test_two_upright_rods_side_by_side_half_a_pixel_off_the_grid_come_back_as_two():
    # Upright rods whose axes lie half a pixel off the pixel grid show no bright line at 3 px/D
    # (each pixel column averages line and rim): only their dark bodies are seen, and the look
    # at the bodies sees each pair as one band two diameters wide, whose axis is the seam
    # between the two rods. (Before the seams were split: 2 rods of 4, each half a D off.)
    table = _pairs([10.0 + 0.5 / PX_PER_D, 22.0 + 0.5 / PX_PER_D], 90.0)
    photo = render_photo(table, PX_PER_D, box_width_d=32.0, seed=1)
    assert np.allclose(np.mod(photo.truth["x_px"], 1.0), 0.5)  # the setting: axes between pixel columns
    detection = detect_rods(photo.image.astype(float), diameter_px=PX_PER_D, length_px=ALPHA * PX_PER_D)
    match = match_rods(detection.rods, photo.truth)
    assert len(detection.rods) == 4
    assert match.n_matched == 4
    assert np.abs(match.across_error_d).max() <= 0.2


#: A patch of a settled pile (``rodsim.pile.build_pile(8, 1, width_d=32.0, n_rods=250)``): the
#: rods within 1.5 rod lengths of three lying side by side against the right wall (rows 13,
#: 15 and 17, their tips at x = 32 D).
WALL_PATCH = pd.DataFrame({
    "x": [22.667, 18.373, 16.559, 28.657, 21.036, 19.313, 18.164, 30.627, 21.540, 30.603, 22.872, 27.297,
          19.084, 27.986, 23.568, 27.984, 25.183, 27.955, 28.261, 31.479, 30.095],
    "y": [45.877, 47.163, 49.294, 41.178, 54.070, 56.679, 53.771, 48.185, 47.532, 43.781, 57.200, 43.696,
          54.322, 53.835, 47.797, 52.778, 59.430, 54.837, 59.344, 59.236, 59.269],
    "angle_deg": [36.724, 28.049, 54.570, -41.180, -37.892, -37.896, -37.892, -77.217, 36.724, -76.849,
                  -80.979, -41.177, -37.896, -1.874, 36.725, -2.068, 88.127, -1.875, 75.913, 89.698, 88.124],
}).assign(length=8.0, diameter=1.0)


def test_rods_lying_against_a_wall_end_at_the_wall():
    # Beyond the wall the detector sees the cell mirrored (rodvision.detection.pile_region.mirror_outside_cell),
    # so a rod's line runs on through the wall into its mirror image. (Before the lines were cut
    # at the wall: the top rod of the three against it was placed 0.4 L out, through the wall,
    # and missed; 18 of 21 rods found. The middle one of the three, whose line the two beside
    # it hide, is still missed.)
    photo = render_photo(WALL_PATCH, PX_PER_D, box_width_d=32.0, seed=1)
    _, detection = detect_in_photo(photo.image.astype(float) / 255.0, diameter_px=PX_PER_D, length_px=8.0 * PX_PER_D)
    match = match_rods(detection.rods, photo.truth)
    assert {13, 17} <= set(match.truth_index.tolist())
    assert match.n_matched >= 19


def _levels(rng, groups):
    """Line levels and, per line, whether the dark bodies' look alone saw it: ``groups`` of
    (count, low, high, on_bodies), each spread evenly (by ``rng``) between low and high."""
    levels = np.concatenate([rng.uniform(low, high, count) for count, low, high, _ in groups])
    on_bodies = np.concatenate([np.full(count, seen) for count, _, _, seen in groups])
    return levels, on_bodies


def test_the_slit_cut_keeps_the_rods_lines_beside_many_rods_whose_line_does_not_show():
    # The line levels of a photo of thin rods at 3 px/D where most rods' bright lines show and
    # few slits lie between the rods (benchmarks/detect_accuracy.py --full, typical, alpha 30,
    # seed 2, size given): the dark bodies' look also finds rods whose line does not show, much
    # darker. (Before, Otsu's threshold parted those from the rods' lines, and the cut, at 0.41,
    # dropped every rod whose line shows: 89 rods found of 250.)
    levels, on_bodies = _levels(np.random.default_rng(1), [(130, 0.24, 0.31, True), (200, 0.44, 0.52, False),
                                                           (25, 0.70, 0.85, False)])
    cut = slit_level_cut(levels, on_bodies)
    assert 0.52 < cut < 0.70


def test_the_slit_cut_drops_the_slits_where_the_rods_lines_do_not_show():
    # Under a weak bright line ("hard" photos at 3 px/D) the rods' lines are as dark as their
    # bodies on every look, and the brighter lines are slits of every width: the cut parts the
    # rods from the slits.
    levels, on_bodies = _levels(np.random.default_rng(2), [(300, 0.24, 0.31, True), (80, 0.24, 0.31, False),
                                                           (200, 0.55, 0.85, False)])
    cut = slit_level_cut(levels, on_bodies)
    assert 0.31 < cut < 0.55


#: A patch of a settled pile (``rodsim.pile.build_pile(20, 1, width_d=80.0, n_rods=250)``): the
#: rods within 0.8 rod lengths of row 74, the middle one of three lying side by side at -45
#: degrees (rows 64, 74 and 79 of the pile; here rows 6, 8 and 11), moved 20 D down.
BUNDLE_PATCH = pd.DataFrame({
    "x": [61.959, 69.471, 66.679, 62.567, 70.539, 76.208, 69.093, 58.476, 69.179, 77.113, 78.392, 67.668, 66.051],
    "y": [14.511, 13.869, 12.674, 15.541, 9.044, 24.716, 23.775, 25.857, 22.160, 26.049, 24.817, 21.928, 35.468],
    "angle_deg": [2.742, 2.742, 2.258, 2.743, 25.759, -84.794, -45.879, -81.537, -45.469, -84.920, -86.014, -44.093,
                  44.224],
}).assign(length=20.0, diameter=1.0)


def test_a_rod_in_a_bundle_seen_on_part_of_its_dark_body_is_found():
    # Under a weak bright line ("hard") the look at the dark bodies sees the middle rod of the
    # three only where its neighbours do not lie alongside, a third of its length; stretched over
    # its dark body it is a whole rod, and the rods beside it show it is one of a bundle. (Before
    # it was judged by the length seen, scored too low and missed: 11 of 13 rods found.)
    photo = render_photo(BUNDLE_PATCH, PX_PER_D, box_width_d=80.0, seed=1, **CONDITIONS["hard"])
    _, detection = detect_in_photo(photo.image.astype(float) / 255.0, diameter_px=PX_PER_D, length_px=20.0 * PX_PER_D)
    match = match_rods(detection.rods, photo.truth)
    assert 8 in set(match.truth_index.tolist())
    assert match.n_matched >= 12


def test_rods_lying_flat_on_the_floor_are_found():
    # Below the floor the detector sees the cell mirrored, so a rod lying on it has a dark rim
    # twice as wide on that side; its line's centre shifts towards the other, narrow rim, which
    # at 3 px/D blurs into the background, so the line's points lack a dark rim on that side.
    # Along the region's edge one rim suffices. (Before, on this photo of
    # benchmarks/detect_accuracy.py --full, size given, the three rods lying flat were missed.)
    pile = build_pile(20, 1, width_d=80.0, n_rods=250)
    photo = render_photo(pile.table, PX_PER_D, box_width_d=pile.meta["box_width"], seed=1, **CONDITIONS["typical"])
    _, detection = detect_in_photo(photo.image.astype(float) / 255.0, diameter_px=PX_PER_D, length_px=20.0 * PX_PER_D)
    match = match_rods(detection.rods, photo.truth)
    flat = np.flatnonzero((photo.truth["y"] < 0.501) & (photo.truth["angle_deg"].abs() < 0.01))
    assert len(flat) == 3
    assert set(flat) & set(match.truth_index.tolist())
    assert match.n_matched >= 0.9 * len(photo.truth)


def test_thin_rods_are_found_as_well_with_the_diameter_given_8_percent_large():
    # The calibration measures thin rods on blurred photos a few per cent too wide (3.24-3.30 px
    # for 3). (Before the look at the dark bodies narrowed its ring to 0.9 D: F1 0.847 at the
    # true diameter, 0.757 at 1.08 times it, rods side by side lost to the neighbour's bright
    # line inside the ring.)
    pile = build_pile(8, 1, width_d=32.0, n_rods=80)
    photo = render_photo(pile.table, PX_PER_D, box_width_d=pile.meta["box_width"], seed=1, **CONDITIONS["typical"])
    image = photo.image.astype(float) / 255.0
    f1 = {}
    for factor in (1.0, 1.08):
        _, detection = detect_in_photo(image, diameter_px=factor * PX_PER_D, length_px=0.95 * 8 * PX_PER_D)
        f1[factor] = detection_scores(detection.rods, photo.truth)["f1"]
    assert f1[1.0] >= 0.89  # measured 0.906 at both
    assert f1[1.08] >= f1[1.0] - 0.03


def test_the_slit_cut_keeps_thin_lines_whose_level_spreads_where_the_look_shows_lines():
    # A thin bright line's level spreads with its place on the pixel grid (about 0.55 to 0.73 on a tune
    # photo at 8 px/D): where the look shows the rods' line, most lines are rods' and the cut lies
    # a margin above their median, keeping all of them; slits of background (0.95 to 1) still go.
    rng = np.random.default_rng(3)
    rods, _ = _levels(rng, [(200, 0.55, 0.73, False)])
    with_slits, _ = _levels(rng, [(200, 0.55, 0.73, False), (30, 0.95, 1.0, False)])
    assert slit_level_cut(rods, floor_percentile=50.0) > 0.73
    assert slit_level_cut(rods) < 0.73  # at the lower quartile (no line learned) it cuts rods
    assert 0.73 < slit_level_cut(with_slits, floor_percentile=50.0) < 0.95
