"""The photo pipeline around the detector: the cell in the photo, overlays, and `rodvision analyze` end to end."""

import json

import cv2
import numpy as np
import pandas as pd
import pytest

from rodsim.errors import InputError
from rodsim.geometry import RECTANGLE, half_extents
from rodsim.render import CONDITIONS, render_photo, write_photo
from rodsim.rodtable import read_rod_table
from rodvision.analyze import analyze_batch, analyze_photo
from rodvision.cli import main
from rodvision.detection.matching import match_rods
from rodvision.detection.overlay import angle_colours_bgr, draw_overlay
from rodvision.detection.pile_region import find_cell, find_pile_region

ALPHA = 10.0
BOX_WIDTH_D = 50.0


def _lattice_pile(seed=0):
    """Eight rods of aspect ratio 10 at random angles on a 12 D lattice (their discs never meet)."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid([6.5, 18.5, 30.5, 42.5], [6.0, 18.0])
    return pd.DataFrame(
        {"x": x.ravel(), "y": y.ravel(), "angle_deg": rng.uniform(-89.0, 90.0, 8), "length": ALPHA, "diameter": 1.0}
    )


def _top_of_rods_d(table):
    theta = np.deg2rad(table["angle_deg"].to_numpy())
    return max(y + half_extents(t, ALPHA, 1.0, RECTANGLE)[1] for y, t in zip(table["y"], theta))


def _render(px_per_d, condition="clean", table=None, seed=1, rotation_deg=0.0):
    table = _lattice_pile() if table is None else table
    return render_photo(
        table, px_per_d, box_width_d=BOX_WIDTH_D, **CONDITIONS[condition], seed=seed, rotation_deg=rotation_deg
    )


def _unit(image):
    return image.astype(np.float64) / np.iinfo(image.dtype).max


# --------------------------------------------------------------------------- the cell and the pile


@pytest.mark.parametrize("px_per_d", [3, 5, 12])
@pytest.mark.parametrize("condition", ["clean", "typical", "hard"])
def test_walls_and_floor_are_found_within_half_a_pixel(px_per_d, condition):
    photo = _render(px_per_d, condition)
    _assert_cell_matches_the_render(photo, px_per_d, tolerance_px=0.5, rotation_tolerance_deg=0.05)


@pytest.mark.parametrize("rotation_deg", [-3.0, 1.5])
@pytest.mark.parametrize("condition", ["clean", "hard"])
def test_a_turned_camera_is_found_and_taken_out(rotation_deg, condition):
    photo = _render(6, condition, rotation_deg=rotation_deg)
    cell = _assert_cell_matches_the_render(photo, 6, tolerance_px=1.0, rotation_tolerance_deg=0.1)
    assert cell.rotation_deg == pytest.approx(rotation_deg, abs=0.1)


def _assert_cell_matches_the_render(photo, px_per_d, tolerance_px, rotation_tolerance_deg):
    region = find_pile_region(_unit(photo.image), float(px_per_d))
    frame, cell = photo.frame, region.cell
    assert all(cell.found.values())
    assert cell.origin_x_px == pytest.approx(frame.origin_x_px, abs=tolerance_px)
    assert cell.origin_y_px == pytest.approx(frame.origin_y_px, abs=tolerance_px)
    assert cell.width_px == pytest.approx(BOX_WIDTH_D * px_per_d, abs=tolerance_px)
    assert cell.rotation_deg == pytest.approx(frame.rotation_deg, abs=rotation_tolerance_deg)
    assert region.box_width_d == pytest.approx(BOX_WIDTH_D, abs=tolerance_px / px_per_d)
    # pile coordinates of the truth rods' pixel centres come back as their pile positions
    x_d, y_d = region.frame.pixel_to_pile_xy(photo.truth["x_px"], photo.truth["y_px"])
    np.testing.assert_allclose(x_d, photo.truth["x"], atol=tolerance_px / px_per_d)
    np.testing.assert_allclose(y_d, photo.truth["y"], atol=tolerance_px / px_per_d)
    return cell


def test_band_profiles_are_numpys_percentile_bit_for_bit():
    # the cell's edges come from these profiles: a faster percentile must not move them at all
    from rodvision.detection.pile_region import _upper_percentile

    rng = np.random.default_rng(0)
    for n in [1, 2, 3, 20, 21, 64, 540, 2160]:
        values = rng.random((n, 9)).astype(np.float32)
        values[: n // 2] = values[0]  # ties
        for axis in (0, 1):
            found = _upper_percentile(values, 95, axis)
            expected = np.percentile(values, 95, axis=axis)
            assert found.dtype == expected.dtype and np.array_equal(found, expected)


@pytest.mark.parametrize("px_per_d", [4, 8])
def test_free_surface_is_the_top_of_the_rods_and_the_mask_holds_them(px_per_d):
    photo = _render(px_per_d, "typical")
    region = find_pile_region(_unit(photo.image), float(px_per_d))
    top_y_px = photo.frame.origin_y_px - _top_of_rods_d(photo.truth) * px_per_d
    assert np.nanmin(region.surface_y_px) == pytest.approx(top_y_px, abs=0.5 * px_per_d)
    rows = np.round(photo.truth["y_px"]).astype(int)
    cols = np.round(photo.truth["x_px"]).astype(int)
    assert region.pile_mask[rows, cols].all()
    assert not region.pile_mask[: int(top_y_px) - px_per_d].any()  # clear cell above the pile
    assert not region.pile_mask[int(region.cell.origin_y_px) + 1 :].any()  # the floor band


def test_the_interior_mask_holds_the_pixels_whose_centres_lie_inside_the_cell():
    # the mask is worked out in blocks of rows: each of them (the last one short) must agree
    from rodvision.detection.pile_region import MASK_BLOCK_ROWS, Cell

    rows, cols = 2 * MASK_BLOCK_ROWS + 22, 90
    cell = Cell(origin_x_px=10.3, origin_y_px=rows - 9.4, width_px=71.7, rotation_deg=2.5, shape_px=(rows, cols),
                found={"left_wall": True, "right_wall": True, "floor": True})
    x_px, y_px = cell.frame().pixel_to_pile_xy(np.arange(cols)[None, :], np.arange(rows)[:, None])
    inside = (x_px > 0) & (x_px < cell.width_px) & (y_px > 0)
    clear = (np.abs(x_px) > 1e-3) & (np.abs(x_px - cell.width_px) > 1e-3) & (np.abs(y_px) > 1e-3)  # of float32 rounding
    mask = cell.interior_mask()
    assert mask.dtype == bool and mask.shape == (rows, cols)
    assert np.array_equal(mask[clear], inside[clear]) and 0 < inside.sum() < inside.size


def test_the_pile_region_is_the_same_with_the_interior_mask_given():
    photo = _render(5, "typical", rotation_deg=1.5)
    image = _unit(photo.image)
    cell = find_cell(image)
    found, given = find_pile_region(image, 5.0), find_pile_region(image, 5.0, cell, cell.interior_mask())
    assert found.cell == given.cell and np.array_equal(found.pile_mask, given.pile_mask)
    assert np.array_equal(found.surface_y_px, given.surface_y_px, equal_nan=True)


def test_a_photo_cropped_inside_the_cell_reports_no_walls():
    photo = _render(5)
    inside = photo.image[:, 20:-20]  # the walls are 2 D = 10 px wide
    cell = find_cell(_unit(inside))
    assert cell.found == {"left_wall": False, "right_wall": False, "floor": True}
    assert (cell.origin_x_px, cell.width_px) == (-0.5, inside.shape[1]) and cell.rotation_deg == pytest.approx(0.0, abs=1e-9)


# --------------------------------------------------------------------------- overlays


def test_overlay_draws_each_rod_in_its_angle_colour_along_its_axis():
    image = np.full((60, 100), 0.8)
    rods = pd.DataFrame(
        {"x_px": [30.0, 70.0], "y_px": [30.0, 30.0], "angle_deg": [0.0, 90.0], "length_px": [40.0, 40.0], "diameter_px": [6.0, 6.0]}
    )
    canvas = draw_overlay(image, rods)
    colours = angle_colours_bgr([0.0, 90.0])
    assert canvas.shape == (60, 100, 3) and canvas.dtype == np.uint8
    np.testing.assert_array_equal(canvas[30, 20], colours[0])  # on the horizontal rod, left of its centre
    np.testing.assert_array_equal(canvas[45, 70], colours[1])  # on the vertical rod, below its centre
    assert (canvas[55, 5] == round(0.8 * 255 * 0.6)).all()  # the dimmed photo elsewhere
    assert not np.array_equal(colours[0], angle_colours_bgr([45.0])[0])
    np.testing.assert_array_equal(angle_colours_bgr([-89.9])[0], angle_colours_bgr([90.0])[0])


def test_overlay_draws_the_walls_and_floor_found_and_no_side_that_was_not_seen():
    from rodvision.detection.pile_region import Cell

    image = np.full((60, 100), 0.8)
    rods = pd.DataFrame(columns=["x_px", "y_px", "angle_deg", "length_px", "diameter_px"], dtype=float)
    found = {"left_wall": True, "right_wall": False, "floor": True}
    cell = Cell(origin_x_px=10.5, origin_y_px=50.5, width_px=89.0, rotation_deg=0.0, shape_px=(60, 100),
                found=found, rotation_source="walls", polarity="dark")
    canvas = draw_overlay(image, rods, cell).astype(int)
    dimmed = round(0.8 * 255 * 0.6)
    assert (canvas[30, 10] > dimmed + 50).all() and (canvas[50, 60] > dimmed + 50).all()  # left wall, floor
    assert (canvas[30, 99] == dimmed).all()  # the right side, not seen, is the photo's edge: not drawn


# --------------------------------------------------------------------------- analyze, end to end


@pytest.fixture(scope="module")
def photo_folder(tmp_path_factory):
    """A clean rendered photo, an empty cell, a text file, an empty file; and the truth."""
    folder = tmp_path_factory.mktemp("photos")
    photo = _render(8)
    write_photo(photo, folder / "pile.png")
    empty = photo.image.copy()  # the same cell with its rods taken out: clear background inside
    empty[find_cell(_unit(empty)).interior_mask()] = np.median(photo.image[:5])
    cv2.imwrite(str(folder / "empty_cell.png"), empty)
    (folder / "notes.png").write_text("not a photo\n")
    (folder / "zero.png").write_bytes(b"")
    return folder, photo


def test_analyze_photo_gives_pile_columns_that_agree_with_the_truth(photo_folder):
    folder, photo = photo_folder
    analysis = analyze_photo(folder / "pile.png", diameter_px=8.0, length_px=80.0)
    matching = match_rods(analysis.rods, photo.truth)
    assert matching.n_matched >= 7
    found = analysis.rods.iloc[matching.detected_index]
    truth = photo.truth.iloc[matching.truth_index]
    for name in ("x", "y"):
        np.testing.assert_allclose(found[name], truth[name], atol=0.25)
    np.testing.assert_allclose(found["length"], found["length_px"] / 8.0)
    np.testing.assert_allclose(found["diameter"], 1.0)
    assert (analysis.diameter_source, analysis.length_source) == ("given", "given")
    assert analysis.measures.scalars["n_rods"] == len(analysis.rods)


def test_auto_calibration_is_recorded_and_an_empty_cell_is_a_clear_failure(photo_folder):
    folder, _ = photo_folder
    analysis = analyze_photo(folder / "pile.png")
    assert (analysis.diameter_source, analysis.length_source) == ("auto", "auto")
    assert analysis.diameter_px == pytest.approx(8.0, rel=0.1)
    assert analysis.length_px == pytest.approx(80.0, rel=0.1)
    with pytest.raises(InputError) as info:
        analyze_photo(folder / "empty_cell.png")
    assert "empty_cell.png" in str(info.value) and "no rods" in str(info.value)


def test_a_turned_camera_gives_pile_angles_and_keeps_the_angles_as_seen(tmp_path):
    photo = _render(8, "typical", rotation_deg=2.0)
    write_photo(photo, tmp_path / "turned.png")
    analysis = analyze_photo(tmp_path / "turned.png", diameter_px=8.0, length_px=80.0)
    assert analysis.region.cell.rotation_deg == pytest.approx(2.0, abs=0.1)
    matching = match_rods(analysis.rods.assign(angle_deg=analysis.rods["angle_seen_deg"]), photo.truth)
    assert matching.n_matched >= 7
    found = analysis.rods.iloc[matching.detected_index]
    truth = photo.truth.iloc[matching.truth_index]
    pile_error_deg = (found["angle_deg"].to_numpy() - truth["angle_pile_deg"].to_numpy() + 90.0) % 180.0 - 90.0
    assert np.abs(pile_error_deg).max() < 1.0
    for name in ("x", "y"):
        np.testing.assert_allclose(found[name], truth[name], atol=0.25)


def test_cli_batch_writes_outputs_lists_failures_and_exits_non_zero(photo_folder, tmp_path, capsys):
    folder, photo = photo_folder
    out = tmp_path / "results"
    out.mkdir()
    (out / "notes.rods.csv").write_text("stale from an earlier run\n")
    names = ["pile.png", "empty_cell.png", "notes.png", "zero.png", "missing.png"]
    with pytest.raises(SystemExit) as exit_info:
        main(["analyze", *(str(folder / name) for name in names), "--out", str(out), "--diameter-px", "8", "--length-px", "80"])
    assert exit_info.value.code == 1
    errors = [line for line in capsys.readouterr().err.splitlines() if line.startswith("rodvision analyze: failed: ")]
    for name, reason in [("empty_cell.png", "no rods"), ("notes.png", "not a readable"), ("zero.png", "empty"), ("missing.png", "no such file")]:
        assert any(name in line and reason in line for line in errors), (name, errors)

    rods = read_rod_table(out / "pile.rods.csv", require_pixels=True)
    assert "score" in rods and len(rods) >= 7
    assert (out / "pile.overlay.png").is_file() and (out / "pile.voids.csv").is_file()
    assert cv2.imread(str(out / "pile.overlay.png")).shape[:2] == photo.image.shape
    assert sorted(path.name for path in out.iterdir()) == sorted(
        ["pile.rods.csv", "pile.overlay.png", "pile.voids.csv", "summary.csv", "summary.json"]
    )  # nothing from the failures, not even the stale file, and no temporary files

    summary = pd.read_csv(out / "summary.csv")
    assert summary["file"].tolist() == [str(folder / name) for name in names]
    assert summary["status"].tolist() == ["ok", "failed", "failed", "failed", "failed"]
    ok = summary.iloc[0]
    assert (ok["n_rods"], ok["diameter_px"], ok["diameter_source"], ok["length_source"]) == (len(rods), 8.0, "given", "given")
    assert ok["box_width_d"] == pytest.approx(BOX_WIDTH_D, abs=0.1)
    for column in ("packing_fraction", "Q", "void_exponent", "px_per_d", "length_px"):
        assert column in summary.columns

    report = json.loads((out / "summary.json").read_text())
    assert report["n_photos"] == 5 and report["n_failed"] == 4
    assert [failure["file"] for failure in report["failures"]] == [str(folder / name) for name in names[1:]]
    assert all("\n" not in failure["error"] for failure in report["failures"])
    assert report["settings"]["diameter_px"] == 8.0


def test_batch_refuses_nonsense_parameters_and_clashing_names(photo_folder, tmp_path):
    folder, _ = photo_folder
    with pytest.raises(InputError, match="diameter_px: must be a positive number"):
        analyze_batch([folder / "pile.png"], tmp_path, diameter_px=-3.0, progress=False)
    (tmp_path / "a_file").write_text("")
    with pytest.raises(InputError, match="a_file: the output folder is an existing file"):
        analyze_batch([folder / "pile.png"], tmp_path / "a_file", progress=False)
    twin = tmp_path / "twin"
    twin.mkdir()
    (twin / "pile.png").write_bytes((folder / "pile.png").read_bytes())
    with pytest.raises(InputError, match="would write the same output files pile"):
        analyze_batch([folder / "pile.png", twin / "pile.png"], tmp_path / "out", progress=False)


def test_help_is_quick_to_reach_and_names_the_outputs(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["analyze", "--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    for phrase in ("--diameter-px", "--length-px", "--jobs", "P.rods.csv", "P.overlay.png", "summary.json"):
        assert phrase in text


@pytest.mark.parametrize("diameter_px, message", [
    ("5", "must be a number of pixels"), (None, "must be given"), (-1.0, "must be a positive number"),
    (float("nan"), "must be a positive number"),
])
def test_pile_region_refuses_a_nonsense_rod_size(diameter_px, message):
    with pytest.raises(InputError, match=f"^diameter_px: {message}"):
        find_pile_region(np.full((40, 60), 0.8), diameter_px)


def test_the_summary_holds_the_measures_of_the_written_rod_table(tmp_path):
    # a real pile (150 rods of alpha 10, a bulk window 3 L wide): every measure in summary.csv and
    # summary.json is measure_pile of P.rods.csv in the photo's box, at its default gap tolerance
    from rodsim.pile import build_pile
    from rodvision.measures import default_gap_tol_d, measure_pile

    pile = build_pile(ALPHA, seed=5, n_rods=150, width_d=BOX_WIDTH_D)
    write_photo(_render(8, table=pile.table), tmp_path / "pile.png")
    with pytest.raises(SystemExit) as exit_info:
        main(["analyze", str(tmp_path / "pile.png"), "--out", str(tmp_path / "out"), "--diameter-px", "8", "--length-px", "80"])
    assert exit_info.value.code == 0
    row = pd.read_csv(tmp_path / "out" / "summary.csv").iloc[0]
    photo_json = json.loads((tmp_path / "out" / "summary.json").read_text())["photos"][0]
    rods = read_rod_table(tmp_path / "out" / "pile.rods.csv")
    assert row["box_width_d"] == pytest.approx(BOX_WIDTH_D, abs=0.1)
    assert row["gap_tol_d"] == pytest.approx(default_gap_tol_d(rods)) == pytest.approx(2.0 / 8.0)
    expected = measure_pile(rods, box_width_d=row["box_width_d"], with_curves=False).scalars
    assert expected["n_rods"] == row["n_rods"] == len(rods) and expected["n_rods_bulk"] > 40
    compared = 0
    for key, value in expected.items():
        for source, found in (("summary.csv", row[key]), ("summary.json", photo_json[key])):
            if isinstance(value, str):
                assert found == value, (source, key)
            elif np.isnan(value):
                assert found is None or np.isnan(found), (source, key)
            else:  # the files hold 10 significant digits, and the table read back is rounded to them too
                assert found == pytest.approx(value, rel=1e-6, abs=1e-12), (source, key)
                compared += 1
    assert compared > 2 * 50
    for key in ("packing_fraction", "Q_bulk", "contact_number", "void_exponent"):
        assert np.isfinite(row[key]), key
    voids = pd.read_csv(tmp_path / "out" / "pile.voids.csv")
    assert len(voids) == row["void_count"] > 50
