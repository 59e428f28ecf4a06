"""The rod-table contract and the pile <-> pixel frame."""

import numpy as np
import pandas as pd
import pytest

from rodsim.errors import InputError
from rodsim.frame import ImageFrame
from rodsim.files import write_json
from rodsim.rodtable import (
    normalize_angle_deg, pile_cell, read_pile_meta, read_rod_table, validate_rod_table, write_rod_table,
)


def _table():
    return pd.DataFrame(
        {"x": [1.0, 5.5], "y": [0.5, 3.0], "angle_deg": [0.0, 30.0], "length": [12.0, 12.0], "diameter": [1.0, 1.0]}
    )


def test_angles_fold_into_the_half_open_interval():
    assert normalize_angle_deg([-90.0, 90.0, 270.0, -45.0, 135.0]).tolist() == [90.0, 90.0, 90.0, -45.0, -45.0]


def test_round_trip_through_csv_keeps_values_and_extra_columns(tmp_path):
    table = _table().assign(score=[0.9, 0.8])
    write_rod_table(table, tmp_path / "pile.csv")
    back = read_rod_table(tmp_path / "pile.csv")
    pd.testing.assert_frame_equal(back, table)


@pytest.mark.parametrize(
    "content, message",
    [
        (None, "no such file"),
        ("", "empty"),
        ("x,y,angle_deg,length\n1,2,3,4\n", "missing column"),
        ("x,y,angle_deg,length,diameter\n1,2,oops,4,1\n", "non-numeric"),
        ("x,y,angle_deg,length,diameter\n1,2,3,-4,1\n", "positive"),
        ("x,y,angle_deg,length,diameter\n1,2,-90,4,1\n", "(-90, 90]"),
    ],
)
def test_bad_tables_give_one_line_errors_naming_the_file(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    if content is not None:
        path.write_text(content)
    with pytest.raises(InputError) as info:
        read_rod_table(path)
    text = str(info.value)
    assert "bad.csv" in text and message in text and "\n" not in text


def test_validate_rejects_non_tables():
    with pytest.raises(InputError, match="DataFrame"):
        validate_rod_table([1, 2, 3])


def test_pile_cell_reads_the_box_and_shape_beside_a_table(tmp_path):
    write_rod_table(_table(), tmp_path / "pile.csv")
    assert read_pile_meta(tmp_path / "pile.csv") is None
    assert pile_cell(None) == (None, "rectangle")
    write_json(tmp_path / "pile.json", {"box_width": 120, "shape": "spherocylinder"})
    assert pile_cell(read_pile_meta(tmp_path / "pile.csv")) == (120.0, "spherocylinder")


@pytest.mark.parametrize("meta, message", [
    ({"box_width": -3.0}, "box_width must be a positive number"),
    ({"box_width": "wide"}, "box_width must be a positive number"),
    ({"box_width": 50.0, "shape": "ellipse"}, "shape must be one of"),
])
def test_pile_cell_refuses_nonsense_naming_the_file(meta, message):
    with pytest.raises(InputError, match=f"^pile.json: {message}"):
        pile_cell(meta, source="pile.json")


@pytest.mark.parametrize("rotation_deg", [0.0, 3.0, -7.5])
def test_frame_round_trip_and_angle_as_seen(rotation_deg):
    frame = ImageFrame(px_per_d=5.0, origin_x_px=10.0, origin_y_px=200.0, rotation_deg=rotation_deg)
    table = _table()
    pixels = frame.add_pixel_columns(table)
    back = frame.add_pile_columns(pixels)
    np.testing.assert_allclose(back[["x", "y", "angle_deg", "length"]], table[["x", "y", "angle_deg", "length"]], atol=1e-9)
    # A rod rising to the right in the pile rises to the right on the screen: its upper tip has a smaller y_px.
    rod = pixels.iloc[1]
    theta = np.deg2rad(rod.angle_deg)
    tip_x, tip_y = frame.pile_to_pixel_xy(
        table.x[1] + 0.5 * table.length[1] * np.cos(np.deg2rad(30.0 + 0)),
        table.y[1] + 0.5 * table.length[1] * np.sin(np.deg2rad(30.0)),
    )
    np.testing.assert_allclose(
        [tip_x - rod.x_px, tip_y - rod.y_px], [0.5 * rod.length_px * np.cos(theta), -0.5 * rod.length_px * np.sin(theta)], atol=1e-9
    )


def test_outputs_follow_the_umask_and_a_failed_write_leaves_the_old_file(tmp_path):
    import os

    from rodsim.files import atomic_output

    old_mask = os.umask(0o027)
    try:
        write_rod_table(_table(), tmp_path / "pile.csv")
    finally:
        os.umask(old_mask)
    assert (tmp_path / "pile.csv").stat().st_mode & 0o777 == 0o640
    before = (tmp_path / "pile.csv").read_bytes()
    with pytest.raises(RuntimeError), atomic_output(tmp_path / "pile.csv") as tmp:
        tmp.write_text("half a table")
        raise RuntimeError("writer failed")
    assert (tmp_path / "pile.csv").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["pile.csv"]
