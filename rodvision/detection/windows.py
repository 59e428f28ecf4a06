"""The window of a photo with the most rods in it, where the calibration and the look learner
measure (a few hundred pixels hold enough rods, and cost a fraction of the whole photo)."""

import cv2
import numpy as np


def darkness_sums(image, mask):
    """Integral image (:func:`cv2.integral`) of the photo's brightness, the brightest value
    outside the mask: what :func:`busiest_window` sums windows of."""
    scored = image if mask is None else np.where(mask, image, image.max())
    return cv2.integral(scored, sdepth=cv2.CV_64F)


def busiest_window(image, mask, size_px, sums=None):
    """The square window (at most ``size_px`` wide) of the photo darkest on average: most rods.

    ``sums`` is :func:`darkness_sums` of the photo and mask, if already computed (it is the
    slow part, so a caller looking at several window sizes computes it once).
    """
    height, width = image.shape
    size_y, size_x = min(size_px, height), min(size_px, width)
    if sums is None:
        sums = darkness_sums(image, mask)
    step = max(size_px // 4, 1)
    tops = np.arange(0, height - size_y + 1, step)
    lefts = np.arange(0, width - size_x + 1, step)
    t, l = np.meshgrid(tops, lefts, indexing="ij")
    totals = sums[t + size_y, l + size_x] - sums[t, l + size_x] - sums[t + size_y, l] + sums[t, l]
    best = np.unravel_index(np.argmin(totals), totals.shape)
    top, left = int(tops[best[0]]), int(lefts[best[1]])
    crop = (slice(top, top + size_y), slice(left, left + size_x))
    return image[crop], None if mask is None else mask[crop]
