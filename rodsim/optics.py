"""Optics of a backlit rod cell: the lens profile of one rod, and the camera that photographs it.

Light model, from first principles. Each rod is a transparent cylinder (acrylic, refractive index
1.49) lying in the image plane, lit from behind by a diffuse source of finite angular extent. A
ray the camera receives through a rod at normalised impact parameter ``b`` (distance from the
axis over the radius) is bent by the two refractions by ``deflection_deg(b)``. It comes from the
lit source only while that deflection stays inside the source's half-angle, so the middle of the
rod (small deflection) is bright and its rims (large deflection) are dark. The source half-angle
is set so that the bright line covers the middle third of the width, as in the reference photos.

The camera chain turns the rods' transmission map into the recorded image: optical blur
(Gaussian point-spread function, given by its full width at half maximum), illumination
(linear gradient and vignetting), photon and read noise, quantisation to 8 or 16 bits, and
optionally a JPEG round trip. The blur acts on the pixel-integrated image (a discrete Gaussian),
which keeps every centroid and axis and is exact for features wider than a pixel.

Noise is given as Gaussian standard deviations in units of the background level: with
``photon_noise=0.03`` a pixel of the clear background has a 3 % standard deviation, and a pixel
of brightness ``I`` has ``0.03 * sqrt(I / background)`` of the background (shot noise);
``read_noise`` adds the same standard deviation to every pixel, dark or bright.
"""

import numpy as np
from scipy.special import erfc

REFRACTIVE_INDEX = 1.49
"""Acrylic (PMMA), the rods of the reference experiment."""

LINE_HALF_WIDTH = 1.0 / 3.0
"""Half-width of the bright line in units of the rod radius: the line covers the middle third."""

SOURCE_EDGE_SOFTNESS_DEG = 4.0
"""Angular softness (Gaussian sigma, degrees) of the edge of the diffuse light source."""

BACKGROUND_LEVEL = 0.8
"""Brightness of the clear background at the best-lit point, as a fraction of full scale."""

FWHM_PER_SIGMA = 2.0 * np.sqrt(2.0 * np.log(2.0))
"""Full width at half maximum of a Gaussian over its standard deviation (2.355)."""

PROFILE_SAMPLES = 1025
"""Number of samples of the lens profile over 0 <= b <= 1 (interpolated linearly)."""


def deflection_deg(impact, refractive_index=REFRACTIVE_INDEX):
    """Deflection of a ray crossing a cylinder perpendicular to its axis.

    Parameters
    ----------
    impact : array_like
        Normalised impact parameter ``b`` in [0, 1]: distance of the ray from the axis over the
        radius.
    refractive_index : float
        Of the rod relative to its surroundings.

    Returns
    -------
    numpy.ndarray
        Total deflection in degrees, ``2 (asin b - asin(b / n))``: 0 on the axis, rising to the rims.
    """
    impact = np.clip(np.asarray(impact, dtype=float), 0.0, 1.0)
    return np.rad2deg(2.0 * (np.arcsin(impact) - np.arcsin(impact / refractive_index)))


def line_profile(samples=PROFILE_SAMPLES):
    """Fraction of the back light that reaches the camera across a rod (1 on the axis, 0 at the rims).

    Returns
    -------
    numpy.ndarray
        ``samples`` values of the acceptance at ``b = linspace(0, 1, samples)``; it falls to 1/2
        at ``b = LINE_HALF_WIDTH``.
    """
    source_half_angle_deg = deflection_deg(LINE_HALF_WIDTH)
    excess_deg = deflection_deg(np.linspace(0.0, 1.0, samples)) - source_half_angle_deg
    return 0.5 * erfc(excess_deg / (np.sqrt(2.0) * SOURCE_EDGE_SOFTNESS_DEG))


def illumination(shape_px, gradient=0.0, gradient_angle_deg=0.0, vignetting=0.0):
    """Relative brightness of the back light over the image (1 at the best-lit point).

    Parameters
    ----------
    shape_px : tuple of int
        Image (rows, columns).
    gradient : float
        Fractional fall of brightness from the brightest to the darkest edge of the image along
        ``gradient_angle_deg`` (0.3: the dark side gets 30 % less light).
    gradient_angle_deg : float
        Direction, counter-clockwise from the image's +x axis as seen, in which light falls off.
    vignetting : float
        Fractional fall of brightness from the image centre to its corners (quadratic in radius).

    Returns
    -------
    numpy.ndarray
        float32 array of ``shape_px``.
    """
    rows, cols = shape_px
    y_px, x_px = np.mgrid[0:rows, 0:cols].astype(np.float32)
    y_px -= (rows - 1) / 2.0
    x_px -= (cols - 1) / 2.0
    light = np.ones(shape_px, dtype=np.float32)
    if gradient:
        theta = np.deg2rad(gradient_angle_deg)
        along = x_px * np.float32(np.cos(theta)) - y_px * np.float32(np.sin(theta))
        span = along.max() - along.min()
        light *= 1.0 - np.float32(gradient) * (along - along.min()) / max(span, 1.0)
    if vignetting:
        corner_sq = max(((rows - 1) / 2.0) ** 2 + ((cols - 1) / 2.0) ** 2, 1.0)
        light *= 1.0 - np.float32(vignetting) * (x_px**2 + y_px**2) / np.float32(corner_sq)
    return light / light.max()


def expose(transmission, light, *, blur_px, photon_noise, read_noise, bit_depth, jpeg_quality, rng,
           background_level=BACKGROUND_LEVEL, poisson=False):
    """Take the photo of a transmission map: blur, light, noise, quantise, and optionally JPEG.

    Parameters
    ----------
    transmission : numpy.ndarray
        float32 fraction of the back light that each pixel passes (already pixel-integrated).
    light : numpy.ndarray
        Relative illumination, as from :func:`illumination`.
    blur_px : float
        Full width at half maximum of the Gaussian point-spread function, in pixels (0: none).
    photon_noise, read_noise : float
        Noise standard deviations in units of the background level (see the module docstring).
    bit_depth : {8, 16}
        Of the output.
    jpeg_quality : int or None
        If set, the image goes through a JPEG encode/decode at this quality (8-bit only).
    rng : numpy.random.Generator
        Source of the noise.
    background_level : float
        Recorded level of the clear, best-lit background, as a fraction of full scale.
    poisson : bool
        Draw the shot noise from a Poisson law (``1 / photon_noise**2`` photons at the
        background level) instead of its Gaussian approximation.

    Returns
    -------
    numpy.ndarray
        uint8 or uint16 image, exactly as it is to be written.
    """
    import cv2

    signal = transmission
    if blur_px > 0:
        sigma_px = blur_px / FWHM_PER_SIGMA
        signal = cv2.GaussianBlur(signal, (0, 0), sigmaX=sigma_px, sigmaY=sigma_px, borderType=cv2.BORDER_REFLECT)
    signal = signal * light  # in units of the background level
    if poisson and photon_noise > 0:
        photons_at_background = 1.0 / photon_noise**2
        signal = rng.poisson(np.maximum(signal, 0.0) * photons_at_background).astype(np.float32)
        signal = signal / np.float32(photons_at_background)
        if read_noise > 0:
            signal = signal + np.float32(read_noise) * rng.standard_normal(signal.shape, dtype=np.float32)
    elif photon_noise > 0 or read_noise > 0:
        sigma = np.sqrt(np.float32(photon_noise) ** 2 * np.maximum(signal, 0.0) + np.float32(read_noise) ** 2)
        signal = signal + sigma * rng.standard_normal(signal.shape, dtype=np.float32)
    full_scale = 2**bit_depth - 1
    counts = np.clip(np.rint(signal * np.float32(background_level * full_scale)), 0, full_scale)
    image = counts.astype(np.uint8 if bit_depth == 8 else np.uint16)
    if jpeg_quality is not None:
        ok, encoded = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)])
        if not ok:
            raise RuntimeError("JPEG encoding failed")
        image = cv2.imdecode(encoded, cv2.IMREAD_GRAYSCALE)
    return image
