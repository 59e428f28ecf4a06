"""The angle of repose of hand-built heaps whose flanks have a known slope."""

import numpy as np
import pytest

from rodsim.errors import InputError
from rodvision.measures import angle_of_repose, measure_pile, surface_profile
from test_measures_cases import rod_table


def disc_pyramid(n_base=20, left_d=5.0):
    """Discs close-packed in a triangle: each row one disc shorter, so both flanks rise at 60 degrees."""
    x, y = [], []
    for row in range(n_base):
        x.extend(left_d + 0.5 + 0.5 * row + np.arange(n_base - row))
        y.extend(np.full(n_base - row, 0.5 + row * np.sqrt(3.0) / 2.0))
    return rod_table(x, y, 0.0, 1.0)


def rod_pyramid(n_base=10, length=6.0, step_d=2.0, left_d=4.0):
    """Horizontal rods laid end to end in rows, each row ``step_d`` in from both ends of the one
    below (the rods of a row share its span equally, none shorter than ``length``), up to the
    last row at least ``length`` long."""
    x, y, lengths = [], [], []
    for row in range(n_base):
        span = n_base * length - 2 * row * step_d
        if span < length:
            break
        count = int(np.ceil(span / length))
        pieces = np.full(count, span / count)
        x.extend(left_d + row * step_d + np.cumsum(pieces) - 0.5 * pieces)
        y.extend(np.full(count, 0.5 + row))
        lengths.extend(pieces)
    return rod_table(x, y, 0.0, lengths)


def test_a_close_packed_disc_pyramid_rises_at_60_degrees():
    heap = angle_of_repose(disc_pyramid(), "spherocylinder", box_width_d=30.0)
    assert heap["repose_left_deg"] == pytest.approx(60.0, abs=0.01)
    assert heap["repose_right_deg"] == pytest.approx(60.0, abs=0.01)
    assert heap["repose_deg"] == pytest.approx(60.0, abs=0.01)
    assert heap["repose_top_x_d"] == pytest.approx(15.0, abs=0.5)


@pytest.mark.parametrize("step_d", [1.0, 2.0, 4.0])
def test_a_rod_pyramid_has_the_slope_of_its_steps(step_d):
    expected = np.rad2deg(np.arctan(1.0 / step_d))  # one rod diameter up for each step in
    table = rod_pyramid(n_base=12, step_d=step_d)
    heap = angle_of_repose(table, box_width_d=80.0, bin_L=0.25)
    assert heap["repose_left_deg"] == pytest.approx(expected, abs=0.6)  # the staircase of rod ends
    assert heap["repose_right_deg"] == pytest.approx(expected, abs=0.6)
    assert heap["repose_left_err_deg"] < 1.5


def test_measure_pile_reports_the_heap_and_its_surface():
    table = disc_pyramid()
    measures = measure_pile(table, box_width_d=30.0, shape="spherocylinder", n_bootstrap=0)
    assert measures.scalars["repose_deg"] == pytest.approx(60.0, abs=0.01)
    x_d, height_d = surface_profile(table, "spherocylinder", 30.0, 0.5)
    np.testing.assert_array_equal(measures.curves["free_surface"]["height_d"], height_d)
    assert measures.curves["free_surface"]["x_d"].iloc[0] == pytest.approx(0.25)


def test_bad_bins_are_refused():
    with pytest.raises(InputError, match="bin_L"):
        angle_of_repose(disc_pyramid(), "spherocylinder", bin_L=0.0)
