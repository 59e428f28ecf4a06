"""measure_pile, PileMeasures.write and ``rodvision measure`` on hand-built and sample piles."""

import json

import numpy as np
import pandas as pd
import pytest

from rodsim.errors import InputError
from rodsim.files import write_json
from rodsim.rodtable import write_rod_table
from rodvision.cli import main
from rodvision.measures import contacts, measure_pile, order_parameter
from rodsim.pile import build_pile
from test_measures_cases import brick, disc_lattice, sample_corner

REQUIRED_KEYS = (
    "n_rods", "Q", "Q_inf", "packing_fraction", "packing_fraction_whole", "contact_number", "number_density",
    "number_density_L2", "rcm_number_density", "rcm_number_density_rectangle", "rcm_number_density_spherocylinder",
    "void_count", "void_exponent", "void_exponent_err", "void_xmin", "void_ks_pvalue", "gap_tol_d", "window_x_min",
    "window_x_max", "window_y_min", "window_y_max", "angle_bins", "void_seed", "void_n_bootstrap", "Q_bulk", "Q_bulk_err",
    "Q_squared", "S", "S_err", "Q2_plus_S2", "contact_number_no_rattlers", "rattler_fraction", "repose_deg",
    "repose_left_deg", "repose_right_deg",
)
CURVES = ("angle_distribution", "order_vs_height", "orientational_correlation", "void_distribution", "contact_distribution",
          "contacts_vs_gap", "free_surface")


def tall_brick():
    return brick(n_rows=40, n_per_row=8, length=12.0, row_gap_d=0.02, tip_gap_d=0.01)


def test_brick_pile_measures():
    table, width, _ = tall_brick()
    measures = measure_pile(table, box_width_d=width, gap_tol_d=0.05, n_bootstrap=0)
    s = measures.scalars
    assert s["n_rods"] == len(table)
    assert s["Q"] == pytest.approx(1.0) and s["Q_inf"] == pytest.approx(1.0)
    # a bulk brick touches two in its row, two above and two below; the end rods of the short
    # rows miss one in-row neighbour
    in_window = table["x"].between(s["window_x_min"], s["window_x_max"]) & table["y"].between(s["window_y_min"], s["window_y_max"])
    rank = table.groupby("y")["x"].rank()
    row_end = (rank == 1) | (rank == table.groupby("y")["x"].transform("size"))
    assert s["contact_number"] == pytest.approx(np.mean(np.where(row_end[in_window], 5, 6)))
    assert s["n_rods_bulk"] == in_window.sum()
    area = (s["window_x_max"] - s["window_x_min"]) * (s["window_y_max"] - s["window_y_min"])
    assert s["number_density"] == pytest.approx(in_window.sum() / area)
    assert s["number_density_L2"] == pytest.approx(s["number_density"] * 144.0)
    assert s["packing_fraction"] == pytest.approx(1 / 1.02 * 12.0 / 12.01, abs=2e-3)
    assert (s["window_x_min"], s["window_x_max"], s["window_y_min"]) == pytest.approx((12.0, width - 12.0, 12.0))
    assert s["window_y_max"] == pytest.approx(40 * 1.02 - 0.02 - 12.0)
    assert s["void_count"] == 0 and np.isnan(s["void_exponent"])
    np.testing.assert_allclose(measures.curves["order_vs_height"]["Q_h"], 1.0)
    assert set(measures.curves) == set(CURVES)
    assert set(REQUIRED_KEYS) <= set(s)


def test_a_square_lattice_of_discs_is_measured():
    table = disc_lattice(12, 12)
    measures = measure_pile(table, box_width_d=12.0, gap_tol_d=0.05, shape="spherocylinder", n_bootstrap=0)
    s = measures.scalars
    assert s["contact_number"] == pytest.approx(4.0) and s["n_rods_bulk"] > 0
    assert s["void_count"] == 11 * 11
    assert s["n_rods_bulk"] == 10 * 10  # the window, 1 D in from floor, walls and top, holds whole cells
    assert s["packing_fraction"] == pytest.approx(np.pi / 4, rel=5e-4)  # caps of 32 segments a quarter
    assert s["Q"] == pytest.approx(1.0)
    assert s["contact_number_no_rattlers"] == pytest.approx(4.0) and s["rattler_fraction"] == 0.0
    assert np.isnan(s["repose_deg"])  # a flat top from wall to wall: no flanks
    by_gap = measures.curves["contacts_vs_gap"].set_index("gap_d")
    np.testing.assert_allclose(by_gap["contact_number"], [4, 4, 4, 4, 4, 4, 8])  # diagonals at gap sqrt 2 - 1
    assert (by_gap["n_rods"] == 100).all()


def test_bulk_order_is_that_of_the_rods_in_the_window():
    table = sample_corner()
    s = measure_pile(table, box_width_d=100.0, n_bootstrap=0).scalars
    in_window = table["x"].between(s["window_x_min"], s["window_x_max"]) & table["y"].between(s["window_y_min"], s["window_y_max"])
    cos2 = np.cos(np.deg2rad(2 * table["angle_deg"][in_window]))
    assert s["Q_bulk"] == pytest.approx(cos2.mean()) and s["Q_bulk_err"] == pytest.approx(cos2.std() / np.sqrt(in_window.sum()), rel=0.01)
    assert s["Q_inf"] == pytest.approx(s["Q2_plus_S2"], abs=2e-3)  # the binned and unbinned limits
    assert s["Q_squared"] == pytest.approx(s["Q"] ** 2)


def test_a_settled_disc_pile_is_measured():
    # a pile of discs made the fast union of the grown outlines divide by zero (repeated vertices)
    pile = build_pile(1, seed=1, shape="spherocylinder")
    s = measure_pile(pile.table, box_width_d=pile.meta["box_width"], shape="spherocylinder", n_bootstrap=0).scalars
    assert s["void_count"] > 20
    assert 3.0 < s["contact_number"] < 6.0


def test_mirror_leaves_every_measure_unchanged():
    table = sample_corner()
    mirrored = table.assign(x=100.0 - table["x"], angle_deg=np.where(table["angle_deg"] == 90.0, 90.0, -table["angle_deg"]))
    reference = measure_pile(table, box_width_d=100.0, n_bootstrap=20)
    other = measure_pile(mirrored, box_width_d=100.0, n_bootstrap=20)
    assert reference.scalars["void_count"] > 50
    mirror = {"S": -reference.scalars["S"], "repose_top_x_d": 100.0 - reference.scalars["repose_top_x_d"]}
    for left, right in (("repose_left_deg", "repose_right_deg"), ("repose_left_err_deg", "repose_right_err_deg")):
        mirror[left], mirror[right] = reference.scalars[right], reference.scalars[left]
    for key, value in reference.scalars.items():
        value = mirror.get(key, value)
        if key.startswith("window_x"):
            continue
        if isinstance(value, float):
            assert other.scalars[key] == pytest.approx(value, rel=1e-6, abs=1e-9, nan_ok=True), key
        else:
            assert other.scalars[key] == value, key
    assert other.scalars["window_x_min"] == pytest.approx(100.0 - reference.scalars["window_x_max"])
    for name in ("angle_distribution", "contact_distribution"):
        columns = ["count"] if name == "angle_distribution" else ["n_rods"]
        flipped = other.curves[name][columns].to_numpy()
        expected = reference.curves[name][columns].to_numpy()
        np.testing.assert_array_equal(flipped[::-1] if name == "angle_distribution" else flipped, expected)


def test_translation_leaves_order_and_contacts_unchanged():
    table = sample_corner()
    moved = table.assign(x=table["x"] + 250.0, y=table["y"] + 3.0)
    assert order_parameter(moved) == pytest.approx(order_parameter(table))
    assert len(contacts(moved, 0.1)) == len(contacts(table, 0.1))


def test_write_puts_json_and_one_csv_per_curve(tmp_path):
    table, width, _ = tall_brick()
    written = measure_pile(table, box_width_d=width, n_bootstrap=0).write(tmp_path / "out")
    assert sorted(path.name for path in written) == sorted(["measures.json", "voids.csv", *(f"{c}.csv" for c in CURVES)])
    scalars = json.loads((tmp_path / "out" / "measures.json").read_text())  # strict JSON: NaN is null
    assert scalars["void_exponent"] is None and scalars["n_rods"] == len(table)
    assert list(pd.read_csv(tmp_path / "out" / "voids.csv").columns) == ["area_d2", "area_L2", "x", "y"]
    assert not list((tmp_path / "out").glob(".*"))  # no temporary files left


def test_default_gap_tolerance_depends_on_the_table():
    table, width, _ = tall_brick()
    assert measure_pile(table, box_width_d=width, n_bootstrap=0).scalars["gap_tol_d"] == 0.05
    photo_table = table.assign(diameter_px=4.0, x_px=0.0, y_px=0.0, length_px=48.0)
    assert measure_pile(photo_table, box_width_d=width, n_bootstrap=0).scalars["gap_tol_d"] == pytest.approx(0.5)


def test_command_line_reads_box_and_shape_from_the_pile_json(tmp_path, capsys):
    table = sample_corner()
    write_rod_table(table, tmp_path / "pile.csv")
    write_json(tmp_path / "pile.json", {"box_width": 100.0, "shape": "rectangle"})
    with pytest.raises(SystemExit) as done:
        main(["measure", str(tmp_path / "pile.csv"), "--out", str(tmp_path / "m"), "--bootstrap", "10", "--seed", "3"])
    assert done.value.code == 0
    scalars = json.loads((tmp_path / "m" / "measures.json").read_text())
    assert scalars["box_width_d"] == 100.0 and scalars["void_seed"] == 3 and scalars["void_n_bootstrap"] == 10
    assert scalars["void_count"] > 50 and scalars["void_exponent"] > 1
    assert "voids" in capsys.readouterr().out


@pytest.mark.parametrize(
    "content, args, message",
    [
        (None, [], "no such file"),
        ("", [], "empty"),
        ("a,b\n1,2\n", [], "missing column"),
        ("x,y,angle_deg,length,diameter\n5,5,0,10,1\n", ["--gap-tol-d", "-1"], "gap_tol_d"),
        ("x,y,angle_deg,length,diameter\n5,5,0,10,1\n", ["--box-width-d", "0"], "box_width_d"),
    ],
)
def test_command_line_refuses_bad_input_in_one_line(tmp_path, capsys, content, args, message):
    path = tmp_path / "pile.csv"
    if content is not None:
        path.write_text(content)
    with pytest.raises(SystemExit) as done:
        main(["measure", str(path), "--out", str(tmp_path / "m"), *args])
    assert done.value.code == 2
    error = capsys.readouterr().err.strip()
    assert message in error and len(error.splitlines()) == 1
    assert not (tmp_path / "m" / "measures.json").exists()


def test_nonsense_parameters_are_refused():
    table, width, _ = tall_brick()
    with pytest.raises(InputError, match="margin_L"):
        measure_pile(table, margin_L=-1)
    with pytest.raises(InputError, match="shape"):
        measure_pile(table, shape="disc")
