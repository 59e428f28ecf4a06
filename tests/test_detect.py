"""The rod detector and its calibration, against rendered photos with known truth."""

import numpy as np
import pandas as pd
import pytest

from rodsim.errors import InputError
from rodsim.geometry import rods_overlap, shape_code
from rodsim.render import CONDITIONS, render_photo
from rodvision.detection.calibrate import estimate_rod_size_px
from rodvision.detection import detect_rods
from rodvision.detection.scoring import ROD_COLUMNS
from rodvision.detection.matching import detection_scores, match_rods

ALPHA = 10.0


def _rods(x, y, angle_deg, length=ALPHA):
    x = np.atleast_1d(np.asarray(x, dtype=float))
    return pd.DataFrame({"x": x, "y": np.broadcast_to(np.asarray(y, dtype=float), x.shape),
                         "angle_deg": np.broadcast_to(np.asarray(angle_deg, dtype=float), x.shape),
                         "length": length, "diameter": 1.0})


def _random_rods(n, box_d, seed, length=ALPHA):
    """Up to ``n`` rods at random places and angles in a box, none overlapping another (rejection)."""
    rng = np.random.default_rng(seed)
    code = shape_code("rectangle")
    placed = []
    for _ in range(50 * n):
        x, y = rng.uniform(length / 2 + 1, box_d - length / 2 - 1, 2)
        theta = rng.uniform(-np.pi / 2, np.pi / 2)
        if not any(rods_overlap(x, y, theta, length, 1.0, px, py, pt, length, 1.0, code) for px, py, pt in placed):
            placed.append((x, y, theta))
        if len(placed) == n:
            break
    x, y, theta = np.array(placed).T
    return _rods(x, y, np.rad2deg(theta), length)


def _detect(table, px_per_d, box_d, condition="clean", seed=0, **given):
    photo = render_photo(table, px_per_d, box_width_d=box_d, seed=seed, **CONDITIONS[condition])
    if not given:
        given = {"diameter_px": px_per_d, "length_px": ALPHA * px_per_d}
    return detect_rods(photo.image.astype(float), **given), photo


# Near what these 40-rod photos measure (all rods found; angle RMSE 0.007 / 0.05 / 0.075 deg,
# centre RMSE 0.02 / 0.08 / 0.06 D, median length error 0.3 / 2.1 / 2.1 %, Q error < 0.001 for
# clean / typical / hard): one rod missed still passes.
LIMITS = {
    "clean": {"f1": 0.98, "angle_rmse_deg": 0.05, "centre_rmse_d": 0.05, "length": 0.01, "q": 0.005},
    "typical": {"f1": 0.98, "angle_rmse_deg": 0.1, "centre_rmse_d": 0.12, "length": 0.03, "q": 0.005},
    "hard": {"f1": 0.98, "angle_rmse_deg": 0.15, "centre_rmse_d": 0.1, "length": 0.03, "q": 0.005},
}


@pytest.mark.parametrize("condition, px_per_d", [("clean", 5.0), ("typical", 5.0), ("typical", 8.0), ("hard", 8.0)])
def test_random_rods_come_back(condition, px_per_d):
    table = _random_rods(40, 45.0, seed=int(px_per_d))
    detection, photo = _detect(table, px_per_d, 45.0, condition, seed=1)
    scores = detection_scores(detection.rods, photo.truth)
    limits = LIMITS[condition]
    assert scores["f1"] >= limits["f1"]
    assert scores["angle_rmse_deg"] <= limits["angle_rmse_deg"]
    assert scores["centre_rmse_d"] <= limits["centre_rmse_d"]
    assert abs(scores["median_length_error"]) <= limits["length"]
    assert abs(scores["q_error"]) <= limits["q"]
    assert list(detection.rods.columns[: len(ROD_COLUMNS)]) == list(ROD_COLUMNS)
    assert detection.rods["score"].between(0.0, 1.0).all()
    assert detection.calibration["diameter"]["source"] == "given"


def test_one_rod_alone_at_many_angles_and_sub_pixel_offsets():
    rng = np.random.default_rng(4)
    px_per_d = 5.0
    for angle_deg in np.linspace(-87.0, 90.0, 12):
        x, y = 10.0 + rng.uniform(0, 1 / px_per_d, 2)
        detection, photo = _detect(_rods([x], y, angle_deg), px_per_d, 20.0)
        assert len(detection.rods) == 1, f"angle {angle_deg}: {len(detection.rods)} rods"
        match = match_rods(detection.rods, photo.truth)
        assert match.n_matched == 1
        assert abs(match.angle_error_deg[0]) <= 0.3, f"angle {angle_deg}"
        assert np.hypot(match.along_error_d[0], match.across_error_d[0]) <= 0.1, f"angle {angle_deg}"
        assert abs(match.length_error[0]) <= 0.02, f"angle {angle_deg}"


def test_two_rods_end_to_end_come_back_as_two():
    theta = np.deg2rad(25.0)
    centres = np.array([-0.5, 0.5]) * ALPHA  # touching tip to tip along one line
    table = _rods(15.0 + centres * np.cos(theta), 10.0 + centres * np.sin(theta), 25.0)
    detection, photo = _detect(table, 6.0, 30.0)
    match = match_rods(detection.rods, photo.truth)
    assert len(detection.rods) == 2
    assert match.n_matched == 2
    assert np.abs(match.length_error).max() <= 0.03


def test_parallel_rods_side_by_side_at_3_px_per_d_come_back_separately():
    theta = np.deg2rad(30.0)
    offsets = np.arange(4) - 1.5  # four rods touching side by side
    table = _rods(12.0 - offsets * np.sin(theta), 8.0 + offsets * np.cos(theta), 30.0)
    detection, photo = _detect(table, 3.0, 24.0)
    match = match_rods(detection.rods, photo.truth)
    assert len(detection.rods) == 4
    assert match.n_matched == 4
    assert np.abs(match.across_error_d).max() <= 0.2


def test_a_slit_between_two_rods_is_not_a_rod():
    # Two parallel rods D/3 apart leave a bright slit about as wide as a rod's line.
    table = _rods([10.0, 10.0], [5.0, 5.0 + 1.0 + 1.0 / 3.0], 0.0)
    detection, photo = _detect(table, 8.0, 20.0)
    assert len(detection.rods) == 2
    assert match_rods(detection.rods, photo.truth).n_matched == 2


def test_a_rods_line_is_not_chained_with_a_line_beside_it_through_bits_at_its_tip():
    from rodvision.detection.refine import chain_segments

    # Segments along x, 10 px/D: a rod's line 400 px long; beside its right half, 0.6 D off, a
    # seam along a neighbour it touches; just past the rod's tip, a bit of line between the two
    # that lies on each of them (within 0.35 D); and 100 px on, a fragment of the rod's line.
    # (As the left-wall rod of alpha 40 seed 2 at 12 px/D: chained with the seam, its line was
    # fitted between the two and found 273 px long of 480.)
    segments = pd.DataFrame({"x_px": [0.0, 120.0, 205.0, -270.0], "y_px": [0.0, 6.0, 3.0, 0.5],
                             "angle_deg": 0.0, "extent_px": [400.0, 160.0, 3.0, 120.0]})
    chain = chain_segments(segments, 10.0)
    assert chain[0] != chain[1]
    assert chain[0] == chain[3]


def test_a_line_between_two_rods_side_by_side_goes_and_a_rod_found_twice_is_kept_once():
    from rodvision.detection.overlaps import drop_overlaps

    # Lines along x, 5 px/D: two rods 1.1 D apart, with a weaker line seen between them, and a
    # third rod found twice (0.1 D apart) beside them.
    lines = pd.DataFrame({"x_px": 100.0, "y_px": [50.0, 55.5, 52.75, 70.0, 70.5], "angle_deg": 0.0,
                          "length_px": 50.0, "score": [0.9, 0.8, 0.6, 0.9, 0.7],
                          "look": ["plain", "plain", "along", "plain", "along"]})
    kept = drop_overlaps(lines, 5.0)
    assert sorted(kept["y_px"]) == [50.0, 55.5, 70.0]


def test_a_body_line_beside_a_sharper_line_is_moved_to_the_neighbouring_rod():
    from rodvision.detection.overlaps import drop_overlaps

    # Lines along x, 5 px/D: a rod's sharp bright line at y = 52.75, and two lines of the dark
    # bodies 0.55 D either side of it (seen off the axes of a bundle's rods). One diameter
    # beside the sharp line the photo is as dark as a rod's line on the +y side (a neighbour
    # lies there) and background on the other: the first body line moves onto the neighbour's
    # axis, the second goes.
    lines = pd.DataFrame({"x_px": 100.0, "y_px": [50.0, 55.5, 52.75], "angle_deg": 0.0, "length_px": 50.0,
                          "score": [0.9, 0.8, 0.6], "look": ["body", "body", "plain"], "line_level": 0.5,
                          "level_beside_plus": 0.5, "level_beside_minus": 1.0, "level_half_plus": 0.5,
                          "level_half_minus": 0.5, "level_rim_plus": 0.5, "level_rim_minus": 0.5})
    kept = drop_overlaps(lines, 5.0, 50.0, slit_cut=0.7).sort_values("y_px")
    assert kept["y_px"].tolist() == pytest.approx([52.75, 57.75])
    assert kept["look"].tolist() == ["plain", "body"]


def test_a_rod_seen_short_on_its_line_and_whole_on_its_body_keeps_the_whole_length():
    from rodvision.detection.candidates import BESIDE_OFFSETS_D
    from rodvision.detection.overlaps import drop_overlaps

    # One rod along x from 50 to 100 px (5 px/D): its bright line seen from 60 to 85, its dark
    # body over the whole rod 0.2 D beside it; and a second rod end to end with it, seen whole.
    lines = pd.DataFrame({"x_px": [72.5, 75.0, 126.0], "y_px": [40.0, 41.0, 40.0], "angle_deg": 0.0,
                          "length_px": [25.0, 50.0, 50.0], "score": [0.9, 0.9, 0.9], "look": ["plain", "body", "plain"],
                          "line_level": 0.5, **{name: 0.5 for name in BESIDE_OFFSETS_D}})
    kept = drop_overlaps(lines, 5.0, 50.0).sort_values("x_px")
    assert kept["x_px"].tolist() == pytest.approx([75.0, 126.0])
    assert kept["y_px"].tolist() == pytest.approx([40.0, 40.0])  # placed across by the sharper look
    assert kept["length_px"].tolist() == pytest.approx([50.0, 50.0])


def test_thin_rods_of_a_clean_pile_are_found_on_their_bodies_where_their_line_does_not_show():
    from rodsim.pile import build_pile
    from rodvision.analyze import detect_in_photo

    # At 3 px/D a rod half a pixel off the pixel grid shows no bright line (each pixel averages
    # line and rim): the dark bodies find it. Measured: recall 0.96, F1 0.93 (lines alone: 0.81
    # and 0.87).
    pile = build_pile(8, 1, width_d=32.0, n_rods=80)
    photo = render_photo(pile.table, 3.0, box_width_d=32.0, seed=1)
    _, detection = detect_in_photo(photo.image.astype(float) / 255.0, diameter_px=3.0, length_px=24.0)
    scores = detection_scores(detection.rods, photo.truth)
    assert scores["recall"] >= 0.95
    assert scores["f1"] >= 0.92


def test_the_walls_of_the_cell_are_not_rods():
    from rodsim.pile import build_pile
    from rodvision.analyze import detect_in_photo

    # A pile on hard photos, where the dark rod bodies are looked at: there the edge of the region
    # looked at (the walls seen through the mirrored outside) looks like a rod lying along it.
    pile = build_pile(20, 1, width_d=80.0, n_rods=80)
    photo = render_photo(pile.table, 5.0, box_width_d=80.0, seed=1, **CONDITIONS["hard"])
    cell, detection = detect_in_photo(photo.image.astype(float) / 255.0, diameter_px=5.0, length_px=100.0)
    match = match_rods(detection.rods, photo.truth)
    unmatched = detection.rods.drop(index=detection.rods.index[match.detected_index])
    wall_gap_px = np.minimum(unmatched["x_px"] - cell.origin_x_px, cell.origin_x_px + cell.width_px - unmatched["x_px"])
    assert (wall_gap_px > 2.5).all()  # a rod's axis lies half a diameter or more inside a wall
    assert detection_scores(detection.rods, photo.truth)["precision"] >= 0.97  # measured 0.987


def test_illumination_gradient_does_not_change_the_rods():
    table = _random_rods(25, 35.0, seed=2)
    even = render_photo(table, 6.0, box_width_d=35.0)
    graded = render_photo(table, 6.0, box_width_d=35.0, gradient=0.6, gradient_angle_deg=30.0)
    for photo in (even, graded):
        rods = detect_rods(photo.image, diameter_px=6.0, length_px=60.0).rods
        assert detection_scores(rods, photo.truth)["f1"] >= 0.97  # measured 0.980 on both


def test_an_empty_cell_gives_no_rods():
    photo = render_photo(_rods([], 0.0, 0.0), 5.0, box_width_d=30.0, photon_noise=0.03, seed=2)
    assert len(detect_rods(photo.image, diameter_px=5.0, length_px=50.0).rods) == 0
    with pytest.raises(InputError, match="no rods"):
        estimate_rod_size_px(photo.image)


@pytest.mark.parametrize("condition", ["clean", "typical"])
def test_calibration_recovers_rod_size(condition):
    px_per_d = 6.0
    table = _random_rods(40, 45.0, seed=3)
    photo = render_photo(table, px_per_d, box_width_d=45.0, seed=2, **CONDITIONS[condition])
    diameter_px, length_px, info = estimate_rod_size_px(photo.image)
    assert diameter_px == pytest.approx(px_per_d, rel=0.03)  # measured +0.05 % clean, +1.7 % typical
    assert length_px == pytest.approx(ALPHA * px_per_d, rel=0.01)  # measured +0.3 %, +0.2 %
    assert info["diameter"]["source"] == info["length"]["source"] == "auto"
    detection = detect_rods(photo.image)
    assert detection.calibration["diameter"]["source"] == "auto"
    assert detection_scores(detection.rods, photo.truth)["f1"] >= 0.98


@pytest.fixture(scope="module")
def dense_pile():
    """A settled pile of 80 rods of aspect ratio 10: rods touching side by side, in bundles."""
    from rodsim.pile import build_pile

    return build_pile(10, 2, width_d=40.0, n_rods=80)


# Near what is measured: D +2.0 / +4.4 / +1.2 %, F1 0.969 / 0.943 / 0.943, L within 0.5 %.
@pytest.mark.parametrize("condition, px_per_d, diameter_rel, min_f1", [
    ("hard", 5.0, 0.04, 0.95), ("typical", 3.0, 0.07, 0.92), ("hard", 3.0, 0.07, 0.92),
])
def test_thin_rods_with_faint_lines_calibrate_and_come_back(dense_pile, condition, px_per_d, diameter_rel, min_f1):
    from rodvision.analyze import detect_in_photo

    photo = render_photo(dense_pile.table, px_per_d, box_width_d=dense_pile.meta["box_width"], seed=3,
                         **CONDITIONS[condition])
    _, detection = detect_in_photo(photo.image.astype(float) / 255.0)
    assert detection.diameter_px == pytest.approx(px_per_d, rel=diameter_rel)
    assert detection.length_px == pytest.approx(ALPHA * px_per_d, rel=0.03)
    assert detection_scores(detection.rods, photo.truth)["f1"] >= min_f1


@pytest.mark.parametrize("condition, suffice, min_f1", [("clean", True, 0.98), ("typical", False, 0.98), ("hard", False, 0.95)])
def test_the_dark_bodies_are_left_out_only_where_every_rod_shows_its_line(dense_pile, condition, suffice, min_f1):
    # At 5 px/D the look learned says whether every rod shows its line (typical: learned as a dark
    # body, the line too faint to follow; hard: a faint line, many rods seen only on their dark
    # bodies); where it does, the bodies would have added no rods, and the detector's table is
    # that of the bright lines found with the bodies looked at too.
    from rodvision.detection.find import SIZED_BODY_GAIN, bodies_help, find_rods, line_and_body_rods, lines_suffice
    from rodvision.detection import learn_look

    photo = render_photo(dense_pile.table, 5.0, box_width_d=dense_pile.meta["box_width"], seed=3, **CONDITIONS[condition])
    look = learn_look(photo.image, diameter_px=5.0)
    assert lines_suffice(look) == suffice
    found = find_rods(photo.image, 5.0, 50.0, look=look)
    if suffice:
        on_lines, with_bodies = line_and_body_rods(photo.image, 5.0, 50.0, look=look)
        assert not bodies_help(on_lines, with_bodies, SIZED_BODY_GAIN)
        pd.testing.assert_frame_equal(found, on_lines)
    assert detection_scores(found, photo.truth)["f1"] >= min_f1


def test_long_rods_in_bundles_calibrate_to_one_rod_not_three():
    from rodsim.pile import build_pile
    from rodvision.analyze import detect_in_photo

    pile = build_pile(40, 2, width_d=160.0, n_rods=60)
    photo = render_photo(pile.table, 5.0, box_width_d=pile.meta["box_width"], seed=3, **CONDITIONS["typical"])
    _, detection = detect_in_photo(photo.image.astype(float) / 255.0)
    assert detection.diameter_px == pytest.approx(5.0, rel=0.03)  # measured +1.1 %
    assert detection.length_px == pytest.approx(200.0, rel=0.01)  # measured +0.1 %
    assert detection_scores(detection.rods, photo.truth)["f1"] >= 0.98  # measured 1.000


def test_given_diameter_leaves_only_the_length_to_estimate():
    table = _random_rods(30, 40.0, seed=5)
    detection, photo = _detect(table, 6.0, 40.0, diameter_px=6.0)
    assert detection.calibration["diameter"] == {"source": "given", "value_px": 6.0, "spread_px": 0.0}
    assert detection.calibration["length"]["source"] == "auto"
    assert detection.length_px == pytest.approx(60.0, rel=0.03)


@pytest.mark.parametrize("image, given, message", [
    (np.ones((40, 40)), {"diameter_px": 0.0}, "diameter_px"),
    (np.ones((40, 40)), {"diameter_px": -3.0}, "diameter_px"),
    (np.ones((40, 40)), {"diameter_px": float("nan")}, "diameter_px"),
    (np.ones((40, 40)), {"diameter_px": "5"}, "diameter_px"),
    (np.ones((40, 40)), {"diameter_px": 5.0, "length_px": 0.0}, "length_px"),
    (np.ones((40, 40)), {"diameter_px": 5.0, "length_px": 2.0}, "length_px"),
    (np.ones((40, 40, 3)), {"diameter_px": 5.0}, "2-D"),
    (np.ones(40), {"diameter_px": 5.0}, "2-D"),
    (np.zeros((0, 0)), {"diameter_px": 5.0}, "2-D|non-empty"),
    (np.array([["a", "b"], ["c", "d"]]), {"diameter_px": 5.0}, "numeric"),
    (np.full((40, 40), np.nan), {"diameter_px": 5.0}, "NaN"),
])
def test_nonsense_input_is_refused(image, given, message):
    with pytest.raises(InputError, match=message):
        detect_rods(image, **given)


def test_a_mask_of_the_wrong_shape_is_refused():
    with pytest.raises(InputError, match="mask"):
        detect_rods(np.ones((40, 40)), diameter_px=5.0, length_px=50.0, mask=np.ones((20, 20), bool))


def test_tiles_find_the_same_rods_as_the_whole_photo(monkeypatch):
    table = _random_rods(30, 40.0, seed=6)
    photo = render_photo(table, 6.0, box_width_d=40.0, seed=1, **CONDITIONS["typical"])
    whole = detect_rods(photo.image, diameter_px=6.0, length_px=60.0).rods
    monkeypatch.setattr("rodvision.detection.candidates.TILE_CORE_PX", 100)  # about 2 x 2 rod lengths per tile
    tiled = detect_rods(photo.image, diameter_px=6.0, length_px=60.0).rods
    assert len(tiled) == len(whole)
    match = match_rods(tiled, whole.assign(diameter_px=6.0))
    assert match.n_matched == len(whole)
    assert np.abs(match.angle_error_deg).max() < 0.05
