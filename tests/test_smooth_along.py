"""The average of the photo along the rods' direction (rodvision.detection.ridges.smooth_along_lines)."""

import numpy as np

from rodvision.detection import ridges


def _bilinear_mean_along(image, tx, ty, reach):
    """The mean of bilinear samples at p + k t, k = -reach..reach, clamped to the image, for
    every pixel p: plain numpy, in float64, summed in order."""
    rows, cols = image.shape
    r, c = np.mgrid[0:rows, 0:cols].astype(float)
    total = np.zeros((rows, cols))
    for k in range(-reach, reach + 1):
        x = np.clip(c + k * tx.astype(float), 0.0, cols - 1.001)
        y = np.clip(r + k * ty.astype(float), 0.0, rows - 1.001)
        x0, y0 = x.astype(int), y.astype(int)
        fx, fy = x - x0, y - y0
        total += ((1 - fx) * (1 - fy) * image[y0, x0] + fx * (1 - fy) * image[y0, x0 + 1]
                  + (1 - fx) * fy * image[y0 + 1, x0] + fx * fy * image[y0 + 1, x0 + 1])
    return total / (2 * reach + 1)


def test_average_along_is_the_mean_of_bilinear_samples_along_each_direction():
    rng = np.random.default_rng(4)
    image = rng.random((37, 41)).astype(np.float32)
    theta = rng.uniform(0.0, 2.0 * np.pi, image.shape)
    tx, ty = np.cos(theta).astype(np.float32), np.sin(theta).astype(np.float32)
    for reach in (1, 6, 30):  # 30: most samples clamped at the border
        averaged = ridges._average_along(image, tx, ty, reach)
        assert averaged.dtype == np.float32
        np.testing.assert_allclose(averaged, _bilinear_mean_along(image, tx, ty, reach), rtol=0, atol=1e-6)


def test_smoothing_along_straight_lines_keeps_them_as_they_are():
    """A photo of horizontal lines varies only across them: averaged along them, it is unchanged."""
    rows = np.arange(60)
    profile = 0.5 + 0.4 * np.cos(2.0 * np.pi * rows / 12.0)  # lines 12 px apart
    image = np.tile(profile[:, None], (1, 50)).astype(np.float32)
    smoothed = ridges.smooth_along_lines(image, 6.0)
    np.testing.assert_allclose(smoothed[10:-10], image[10:-10], rtol=0, atol=1e-6)
