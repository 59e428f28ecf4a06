"""Find every rod in a backlit photo: centre, angle and length with sub-pixel accuracy.

The stages, each in its own module of :mod:`rodvision.detection`:

0. :mod:`~rodvision.detection.calibrate`: the rod diameter and length, when not given.
1. :mod:`~rodvision.detection.ridges`: divide out the illumination, run a Hessian ridge filter at a scale
   set by the rod diameter D, and keep the centres of bright lines flanked by dark rims, by
   hysteresis on ridge strength relative to the image noise.
2. :mod:`~rodvision.detection.segments`: group those points into straight segments by direction.
3. :mod:`~rodvision.detection.refine`: chain collinear fragments, cut each line into rods where its
   strength fades (rod ends), using the length prior for rods that touch end to end, and fit
   each rod by least squares.
   (:mod:`~rodvision.detection.candidates` runs stages 1-3 over looks and tiles.)
4. :mod:`~rodvision.detection.scoring`: score each rod, drop weak fragments and slits of
   background between rods (brighter than a rod's line seen through the rod).
5. :mod:`~rodvision.detection.overlaps`: drop lines that would make overlapping rods.

Photos of thin rods (under ``ridges.NATIVE_FROM_PX``, 7.9 px/D) are upsampled for the filter
and looked at three times: as they are, averaged along the rods' direction so that weak lines
show, and at the rods' dark bodies (a centre-surround filter whose ridges are the rods' axes)
for lines too weak to see; the bodies' rods are kept where they are many more than the lines'
(:func:`find_rods`). Large photos are processed in overlapping tiles so that memory stays
bounded.

Pixel coordinates: origin at the centre of the top-left pixel, y down; ``angle_deg`` in
(-90, 90], counter-clockwise as seen (a rod rising to the right has a positive angle).
"""

from dataclasses import dataclass, field

import pandas as pd

from rodsim.errors import InputError
from rodvision.detection.calibrate import estimate_rod_size_px
from rodvision.detection.find import find_rods
from rodvision.detection.inputs import check_size_px, checked_image, checked_mask


@dataclass
class Detection:
    """The rods found in one photo.

    Attributes
    ----------
    rods : pandas.DataFrame
        One row a rod: ``x_px``, ``y_px`` (centre), ``angle_deg``, ``length_px`` (tip to tip),
        ``diameter_px``, ``score`` (0..1, how sure the detector is).
    diameter_px, length_px : float
        The rod size used.
    calibration : dict
        ``diameter`` and ``length``: each a dict with ``source`` ("auto" or "given"),
        ``value_px`` and ``spread_px`` (the estimate's spread; 0 when given).
    """

    rods: pd.DataFrame
    diameter_px: float
    length_px: float
    calibration: dict = field(default_factory=dict)


def detect_rods(image, *, diameter_px=None, length_px=None, mask=None):
    """Find the rods in a backlit photo.

    Parameters
    ----------
    image : numpy.ndarray
        2-D photo, background bright (any float or integer scale; the illumination is divided
        out here).
    diameter_px, length_px : float, optional
        Rod diameter and tip-to-tip length in pixels. Estimated from the photo when not given
        (:func:`rodvision.detection.calibrate.estimate_rod_size_px`).
    mask : numpy.ndarray of bool, optional
        Where to look (the pile region); rods are reported only where their line lies in it.

    Returns
    -------
    Detection

    Raises
    ------
    InputError
        The image is not a 2-D numeric array, or a size or the mask makes no sense.
    """
    image = checked_image(image)
    mask = checked_mask(mask, image.shape)
    check_size_px("diameter_px", diameter_px)
    check_size_px("length_px", length_px)
    if diameter_px is not None and length_px is not None and length_px < diameter_px:
        raise InputError(f"length_px: must be at least diameter_px, got {length_px!r} < {diameter_px!r}")
    calibration = {}
    if diameter_px is None or length_px is None:
        auto_d, auto_l, info = estimate_rod_size_px(image, mask=mask, diameter_px=diameter_px)
        calibration["diameter"] = info["diameter"] if diameter_px is None else _given(diameter_px)
        calibration["length"] = info["length"] if length_px is None else _given(length_px)
        diameter_px = auto_d if diameter_px is None else float(diameter_px)
        length_px = auto_l if length_px is None else float(length_px)
    else:
        calibration = {"diameter": _given(diameter_px), "length": _given(length_px)}
    rods = find_rods(image, float(diameter_px), float(length_px), mask)
    return Detection(rods=rods, diameter_px=float(diameter_px), length_px=float(length_px), calibration=calibration)


def _given(value_px):
    return {"source": "given", "value_px": float(value_px), "spread_px": 0.0}
