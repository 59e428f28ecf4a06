"""Thin rods (3 px/D) in bundles: rods side by side whose bright lines do not show."""

import numpy as np
import pandas as pd

from rodsim.render import render_photo
from rodvision.detect import detect_rods
from rodvision.matching import match_rods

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
