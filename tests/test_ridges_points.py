"""Ridge points (rodvision.detection.ridges.ridge_points): their fast paths equal their plain forms, and a
line with dark rims gives its centre."""

import cv2
import numpy as np

from rodvision.detection import ridges


def _groups_reaching(rows, cols, shape, member, reaches):
    """Plain form of ``ridges._in_groups_reaching``: the 8-connected groups of the member
    pixels by ``cv2.connectedComponents``."""
    image = np.zeros(shape, np.uint8)
    image[rows[member], cols[member]] = 1
    n_labels, labels = cv2.connectedComponents(image, connectivity=8)
    label = labels[rows, cols]
    reached = np.zeros(n_labels, bool)
    reached[label[member & reaches]] = True
    return member & reached[label]


def test_groups_reaching_are_those_of_connected_components():
    rng = np.random.default_rng(7)
    for density in (0.05, 0.3, 0.7):  # few, many and almost all pixels joined
        shape = (40, 53)
        rows, cols = np.nonzero(rng.random(shape) < density)  # raster order
        member = rng.random(rows.size) < 0.8
        reaches = rng.random(rows.size) < 0.05
        kept = ridges._in_groups_reaching(rows.astype(np.int64), cols.astype(np.int64), member, reaches)
        assert np.array_equal(kept, _groups_reaching(rows, cols, shape, member, reaches))


def test_groups_reaching_of_no_points_is_empty():
    none = np.zeros(0, np.int64)
    assert ridges._in_groups_reaching(none, none, np.zeros(0, bool), np.zeros(0, bool)).size == 0


def test_flank_drop_is_the_centre_minus_the_brighter_flank():
    rng = np.random.default_rng(8)
    image = rng.random((30, 40)).astype(np.float32)
    n = 3000  # three times that is more than a row of the sample maps
    x, y = rng.uniform(0, 40, n), rng.uniform(0, 30, n)
    theta = rng.uniform(0, np.pi, n)
    nx, ny = np.cos(theta).astype(np.float32), np.sin(theta).astype(np.float32)
    for flank in (1.5, np.float64(2.3)):  # a Python float scales the normals in float32, NumPy's in float64
        centre, before, after = (ridges.sample_bilinear(image, x + step * nx, y + step * ny) for step in (0.0, -flank, flank))
        drop = ridges._flank_drop(image, x, y, nx, ny, flank)
        assert np.array_equal(drop, centre - np.maximum(before, after))


def test_sample_bilinear_of_a_ramp_is_the_ramp():
    """Bilinear interpolation of a linear image is exact (up to cv2.remap's 1/32 px positions), in
    the order of the positions, however many."""
    rows, cols = np.mgrid[0:50, 0:60]
    ramp = (2.0 * cols + 3.0 * rows).astype(np.float32)
    rng = np.random.default_rng(9)
    for n in (1, 100, 9000):
        x, y = rng.uniform(0, 59, (n, 1)), rng.uniform(0, 49, (n, 1))
        samples = ridges.sample_bilinear(ramp, x, y)
        assert samples.shape == (n, 1)
        np.testing.assert_allclose(samples, 2.0 * x + 3.0 * y, rtol=0, atol=5.0 / 64)


def test_ridge_points_follow_the_centre_of_a_line_with_dark_rims():
    """A level bright line centred at y = 20.3, dark rims either side, on a flat background; a
    faint copy at y = 40 is too weak to reach the high threshold and is dropped."""
    y = np.arange(60.0)[:, None]
    profile = (np.exp(-0.5 * ((y - 20.3) / 1.2) ** 2) - 0.6 * np.exp(-0.5 * ((np.abs(y - 20.3) - 3.0) / 1.0) ** 2)
               + 0.05 * np.exp(-0.5 * ((y - 40.0) / 1.2) ** 2))
    image = np.tile(1.0 + profile, (1, 80)).astype(np.float32)
    field = ridges.ridge_field(image, 1.0)
    peak = float(field.strength.max())
    points = ridges.ridge_points(field, 0.01 * peak, 0.5 * peak, 3.0, 0.1)
    assert np.array_equal(points["row"], np.full(80, 20)) and np.array_equal(points["col"], np.arange(80))
    np.testing.assert_allclose(points["y_px"], 20.3, atol=0.02)
    np.testing.assert_allclose(np.abs(points["normal_y"]), 1.0, atol=1e-6)
    assert points["normal_x"].dtype == np.float32
    everything = ridges.ridge_points(field, 0.01 * peak, 0.01 * peak, 3.0, 0.01)
    assert np.array_equal(np.unique(everything["row"]), [20, 40])
