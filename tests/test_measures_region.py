"""The box, the free surface and the bulk window of hand-built piles."""

import numpy as np
import pandas as pd
import pytest

from rodsim.errors import InputError
from rodvision.measures import box_width, bulk_window, free_surface
from rodvision.measures.rods import rod_arrays
from test_measures_cases import brick, rod_table


def test_free_surface_is_the_top_envelope_and_ignores_a_lone_rod():
    table, width, _ = brick(n_rows=30, n_per_row=8, row_gap_d=0.0, tip_gap_d=0.0)
    top = 30.0
    sticking_up = rod_table(50.0, top + 6.0, 90.0, 12.0)  # stands on the pile, 12 D tall
    rods = rod_arrays(pd.concat([table, sticking_up], ignore_index=True))
    surface = free_surface(rods, width)
    assert surface.edges_d[0] == 0.0 and surface.edges_d[-1] == pytest.approx(width)
    np.testing.assert_allclose(surface.height_d, top)
    window = bulk_window(surface, rods.mean_length, margin_L=1.0)
    assert (window.x_min, window.x_max, window.y_min, window.y_max) == pytest.approx((12.0, width - 12.0, 12.0, top - 12.0))
    assert surface.region().area == pytest.approx(width * top)


def test_a_pile_too_small_for_a_bulk_window():
    table, width, _ = brick(n_rows=5, n_per_row=4)
    rods = rod_arrays(table)
    window = bulk_window(free_surface(rods, width), rods.mean_length)
    assert window.is_empty and window.area_d2 == 0.0


def test_box_width_from_the_rods_or_given():
    rods = rod_arrays(rod_table([10.0, 30.0], [0.5, 5.0], [0.0, 90.0], 10.0))
    assert box_width(rods) == pytest.approx(30.5)  # the vertical rod, half a diameter right of its centre
    assert box_width(rods, "spherocylinder") == pytest.approx(30.5)
    assert box_width(rods, box_width_d=50.0) == 50.0
    with pytest.raises(InputError, match="box_width_d"):
        box_width(rods, box_width_d=-3.0)
