"""Test photos of rods drawn with plain numpy and cv2, without :mod:`rodsim` at all.

A rod is a band of width D: inside it the back light passes ``body`` of itself, plus an axial
Gaussian line of full width at half maximum ``line_fwhm_d`` D whose peak adds ``line_peak``
times the background (0: an opaque silhouette or a plain dark body). The photo is drawn 8 times
finer and shrunk (area average: anti-aliased edges), blurred by a Gaussian of ``blur_d`` D,
shaded by an illumination gradient, given Poisson and read noise, and quantised. Front-lit
photos are the backlit photo turned over (rods lighter than a dark background).

    >>> truth = random_rods(60, (300, 400), diameter_px=5.0, length_px=60.0, seed=1)
    >>> image = draw_photo(truth, (300, 400), seed=1)
"""

import cv2
import numpy as np
import pandas as pd
from scipy.spatial import cKDTree

#: The photo is drawn this many times finer, then shrunk.
SUPERSAMPLE = 8
#: The columns of a truth table (those that ``rodvision.detection.match_rods`` reads).
TRUTH_COLUMNS = ["x_px", "y_px", "angle_deg", "length_px", "diameter_px"]


def random_rods(n_rods, shape, *, diameter_px, length_px, seed, bundle_max=1, angle_spread_deg=180.0,
                margin_px=None, tries=4000):
    """Rods placed at random without overlap, optionally in bundles of touching parallel rods.

    Parameters
    ----------
    n_rods : int
        How many rods to try to place (fewer come back where the photo is full).
    shape : (int, int)
        Photo height and width, pixels.
    diameter_px, length_px : float
        Rod size, pixels.
    seed : int
    bundle_max : int
        Each placement is a bundle of 1 to ``bundle_max`` rods side by side, touching.
    angle_spread_deg : float
        Angles uniform in +-half this about 0 (180: any angle).
    margin_px : float, optional
        Rods keep this far from the photo's edges (default one diameter).

    Returns
    -------
    pandas.DataFrame
        ``TRUTH_COLUMNS``, pixel coordinates with the origin at the centre of the top-left
        pixel, y down, ``angle_deg`` counter-clockwise as seen in (-90, 90].
    """
    rng = np.random.default_rng(seed)
    height, width = shape
    margin_px = diameter_px if margin_px is None else margin_px
    along = np.linspace(-0.5, 0.5, max(int(np.ceil(2.0 * length_px / diameter_px)), 2))
    placed, points, tree = [], np.zeros((0, 2)), None
    for _ in range(tries):
        if len(placed) >= n_rods:
            break
        angle = rng.uniform(-0.5, 0.5) * np.deg2rad(angle_spread_deg)
        ux, uy = np.cos(angle), -np.sin(angle)
        n_bundle = int(rng.integers(1, bundle_max + 1))
        x0, y0 = rng.uniform(0, width - 1), rng.uniform(0, height - 1)
        offsets = (np.arange(n_bundle) - 0.5 * (n_bundle - 1)) * diameter_px
        centres = np.stack([x0 - offsets * uy, y0 + offsets * ux], axis=1)
        ends = np.concatenate([c + np.outer(along * length_px, (ux, uy)) for c in centres])
        reach = 0.5 * length_px
        inside = ((centres[:, 0] - reach * abs(ux) >= margin_px) & (centres[:, 0] + reach * abs(ux) <= width - 1 - margin_px)
                  & (centres[:, 1] - reach * abs(uy) >= margin_px) & (centres[:, 1] + reach * abs(uy) <= height - 1 - margin_px))
        if not inside.all():
            continue
        if tree is not None and np.isfinite(tree.query(ends, distance_upper_bound=1.02 * diameter_px)[0]).any():
            continue
        n_take = min(n_bundle, n_rods - len(placed))
        placed += [(cx, cy, np.rad2deg(angle), length_px, diameter_px) for cx, cy in centres[:n_take]]
        points = np.concatenate([points, ends[: n_take * along.size]])
        tree = cKDTree(points)
    truth = pd.DataFrame(placed, columns=TRUTH_COLUMNS)
    truth["angle_deg"] = np.where(truth["angle_deg"] <= -90.0, truth["angle_deg"] + 180.0, truth["angle_deg"])
    return truth


def draw_photo(truth, shape, *, line_fwhm_d=0.25, line_peak=0.6, body=0.3, blur_d=0.15, background=0.45,
               gradient=0.3, photons=2000.0, read_noise=0.003, bits=8, front_lit=False, seed=0):
    """A photo of the rods of ``truth`` (as :func:`random_rods` gives).

    Parameters
    ----------
    truth : pandas.DataFrame
        ``TRUTH_COLUMNS``.
    shape : (int, int)
        Height and width, pixels.
    line_fwhm_d : float
        Full width at half maximum of the axial line, in diameters.
    line_peak : float
        The line's peak above the body, in units of the background (0: no line).
    body : float
        The light the rod passes across its width, as a fraction of the background.
    blur_d : float
        Gaussian blur sigma, diameters.
    background : float
        Background level, fraction of full scale (at the photo's middle).
    gradient : float
        Illumination falls linearly by this fraction across the photo (left to right) and a
        little from the middle to the top and bottom.
    photons : float
        Photons per pixel at full scale (Poisson noise); 0: no shot noise.
    read_noise : float
        Gaussian read noise, fraction of full scale.
    bits : int or None
        Quantise to this many bits (8 or 16: a uint8 or uint16 array); None: float32 in 0..1.
    front_lit : bool
        Turn the photo over: a dark background, rods lighter than it.
    seed : int
        Seed of the noise.

    Returns
    -------
    numpy.ndarray
    """
    height, width = shape
    s = SUPERSAMPLE
    fine = np.ones((height * s, width * s), np.float32)
    for rod in truth.itertuples(index=False):
        _draw_rod(fine, rod, s, line_fwhm_d, line_peak, body)
    image = cv2.resize(fine, (width, height), interpolation=cv2.INTER_AREA)
    diameter_px = float(np.median(truth["diameter_px"])) if len(truth) else 5.0
    if blur_d > 0:
        image = cv2.GaussianBlur(image, (0, 0), blur_d * diameter_px)
    y, x = np.mgrid[0:height, 0:width].astype(np.float32)
    shade = (1.0 - gradient * (x / max(width - 1, 1) - 0.5)) * (1.0 - 0.3 * gradient * ((y / max(height - 1, 1) - 0.5) * 2) ** 2)
    image = background * image * shade
    if front_lit:
        image = 1.0 - image
    rng = np.random.default_rng(seed)
    if photons > 0:
        image = rng.poisson(np.clip(image, 0, None) * photons) / photons
    image = image + rng.normal(0.0, read_noise, image.shape)
    image = np.clip(image, 0.0, 1.0)
    if bits is None:
        return image.astype(np.float32)
    top = 2 ** bits - 1
    return np.round(image * top).astype(np.uint8 if bits <= 8 else np.uint16)


def _draw_rod(fine, rod, s, line_fwhm_d, line_peak, body):
    """Draw one rod's transmission on the fine grid (a pixel of the photo is ``s`` x ``s`` of it)."""
    d_fine = rod.diameter_px * s
    half_l, half_d = 0.5 * rod.length_px * s, 0.5 * d_fine
    theta = np.deg2rad(rod.angle_deg)
    ux, uy = np.cos(theta), -np.sin(theta)
    # Pixel centre x of the photo lies at fine (x + 0.5) * s - 0.5.
    cx, cy = (rod.x_px + 0.5) * s - 0.5, (rod.y_px + 0.5) * s - 0.5
    reach = half_l * max(abs(ux), abs(uy)) + half_d + 2
    x0, x1 = int(max(cx - reach, 0)), int(min(cx + reach + 1, fine.shape[1]))
    y0, y1 = int(max(cy - reach, 0)), int(min(cy + reach + 1, fine.shape[0]))
    corners = np.array([(cx + a * half_l * ux - b * half_d * uy - x0, cy + a * half_l * uy + b * half_d * ux - y0)
                        for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
    inside = np.zeros((y1 - y0, x1 - x0), np.uint8)
    cv2.fillPoly(inside, [np.round(corners * 16).astype(np.int32)], 1, shift=4)
    ys, xs = np.nonzero(inside)
    across = -(xs + x0 - cx) * uy + (ys + y0 - cy) * ux
    sigma_fine = line_fwhm_d * d_fine / (2.0 * np.sqrt(2.0 * np.log(2.0)))
    level = body + (line_peak * np.exp(-0.5 * (across / sigma_fine) ** 2) if line_peak > 0 else 0.0)
    fine[ys + y0, xs + x0] = level
