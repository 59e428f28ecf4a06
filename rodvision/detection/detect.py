"""Find every rod in a backlit photo: centre, angle and length with sub-pixel accuracy.

The stages, each in its own module of :mod:`rodvision.detection`:

0. :mod:`~rodvision.detection.look`: whether the photo is front-lit (then it is turned over, so
   that rods are darker than the background); :mod:`~rodvision.detection.calibrate`: the rod
   diameter and length, when not given; :mod:`~rodvision.detection.look` again: the rods' look
   at that diameter (their cross-section: bright line or not, its width and levels, the body
   level, rim softness, noise), which sets the kind of look the rods are found with and the
   bounds of their line levels (:mod:`~rodvision.detection.levels`).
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
(:func:`find_rods`), and not looked for where the look learned shows every rod's line
(:func:`rodvision.detection.find.lines_suffice`). Large photos are processed in overlapping tiles so that memory stays
bounded.

Pixel coordinates: origin at the centre of the top-left pixel, y down; ``angle_deg`` in
(-90, 90], counter-clockwise as seen (a rod rising to the right has a positive angle).
"""

import dataclasses
from dataclasses import dataclass, field

import pandas as pd

from rodsim.errors import InputError
from rodvision.detection.calibrate import estimate_rod_size_px
from rodvision.detection.find import find_rods
from rodvision.detection.inputs import check_size_px, checked_image, checked_mask
from rodvision.detection.look import AUTO, check_look, fixed_look, is_front_lit, look_at_diameter, working_image
from rodvision.detection.scoring import MIN_SCORE
from rodvision.detection.silhouette import estimate_silhouette_size_px, find_silhouette_rods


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
        ``value_px`` and ``spread_px`` (the estimate's spread; 0 when given); ``look``: the
        look learned (:meth:`rodvision.detection.look.Look.to_dict`, with ``source``: "auto";
        "given" where the kind was forced; "fixed" where too few rods show to learn it from,
        the size being given: then the fixed levels of :mod:`rodvision.detection.levels`).
    """

    rods: pd.DataFrame
    diameter_px: float
    length_px: float
    calibration: dict = field(default_factory=dict)


def detect_rods(image, *, diameter_px=None, length_px=None, mask=None, look=AUTO, min_score=None):
    """Find the rods in a photo of a rod pile (backlit or front-lit).

    Parameters
    ----------
    image : numpy.ndarray
        2-D photo (any float or integer scale; the illumination is divided out here). Rods
        darker than the background (backlit), or lighter than a dark one (front-lit: told from
        the photo, :func:`rodvision.detection.look.is_front_lit`, and the photo turned over).
    diameter_px, length_px : float, optional
        Rod diameter and tip-to-tip length in pixels. Estimated from the photo when not given
        (:func:`rodvision.detection.calibrate.estimate_rod_size_px`).
    mask : numpy.ndarray of bool, optional
        Where to look (the pile region); rods are reported only where their line lies in it.
    look : {"auto", "line", "body", "silhouette"}
        What a rod looks like: learned from the photo ("auto", :func:`learn_look`),
        or forced: "line", a bright axial line (followed by a ridge filter; thin rods are also
        looked for on their dark bodies); "body", a dark body whose line is too faint (the rods
        are looked for on the bodies too, at any width, and those kept; learned, they are kept
        where they are many more than on the lines); "silhouette", opaque rods without a line,
        found by their straight edges and bands split by their width in D, and sized so
        (:mod:`rodvision.detection.silhouette`). A photo learned to be of silhouettes ("auto")
        is looked at as "body": the learner still takes some photos of rods with a clear line for
        silhouettes, where the edge finder misses rods; with a mask, though, the edge finder's rods
        are kept where they fill the photo's dark area best (:func:`rodvision.detection.find.find_rods`). The levels learned bound the rods' line
        levels whatever the kind.
    min_score : float, optional
        Rods scoring below this (0..1) are dropped (default
        :data:`rodvision.detection.scoring.MIN_SCORE`, 0.3); lower finds more faint rods, and more
        false ones.

    Returns
    -------
    Detection

    Raises
    ------
    InputError
        The image is not a 2-D numeric array, a size, the mask, ``look`` or ``min_score`` makes
        no sense, or no rods are seen.
    """
    image = checked_image(image)
    mask = checked_mask(mask, image.shape)
    check_size_px("diameter_px", diameter_px)
    check_size_px("length_px", length_px)
    check_look(look)
    min_score = _checked_min_score(min_score)
    if diameter_px is not None and length_px is not None and length_px < diameter_px:
        raise InputError(f"length_px: must be at least diameter_px, got {length_px!r} < {diameter_px!r}")
    front_lit = is_front_lit(image, mask)
    seen = working_image(image, front_lit)
    calibration = {}
    if diameter_px is None or length_px is None:
        if look == "silhouette":
            auto_d, auto_l, info = estimate_silhouette_size_px(seen, mask)
        else:
            auto_d, auto_l, info = estimate_rod_size_px(seen, mask=mask, diameter_px=diameter_px)
        calibration["diameter"] = info["diameter"] if diameter_px is None else _given(diameter_px)
        calibration["length"] = info["length"] if length_px is None else _given(length_px)
        diameter_px = auto_d if diameter_px is None else float(diameter_px)
        length_px = auto_l if length_px is None else float(length_px)
    else:
        calibration = {"diameter": _given(diameter_px), "length": _given(length_px)}
    try:
        learned, source = look_at_diameter(seen, mask, float(diameter_px), front_lit), "auto"
    except InputError:
        # Too few rods to learn from (the size given): the fixed look; an empty photo gives no rods.
        learned, source = fixed_look(diameter_px, front_lit), "fixed"
    if look != AUTO:
        learned, source = dataclasses.replace(learned, kind=look), "given"
    calibration["look"] = {"source": source, **learned.to_dict()}
    if look == "silhouette":
        rods = find_silhouette_rods(seen, float(diameter_px), float(length_px), mask)
        return Detection(rods=rods, diameter_px=float(diameter_px), length_px=float(length_px), calibration=calibration)
    rods = find_rods(seen, float(diameter_px), float(length_px), mask, learned, min_score,
                     bodies_first=look in ("body", "silhouette"))
    return Detection(rods=rods, diameter_px=float(diameter_px), length_px=float(length_px), calibration=calibration)


def learn_look(image, mask=None, diameter_px=None, *, front_lit=None):
    """Learn what a rod looks like in this photo: its polarity, then the rod diameter when not
    given, then the look at that diameter (:mod:`rodvision.detection.look`).

    Parameters
    ----------
    image : numpy.ndarray
        2-D photo (backlit or front-lit).
    mask : numpy.ndarray of bool, optional
        Where the pile is.
    diameter_px : float, optional
        The rod diameter; calibrated from the photo when not given
        (:func:`rodvision.detection.calibrate.estimate_rod_size_px`, the dearest part).
    front_lit : bool, optional
        The polarity, if known (default: :func:`rodvision.detection.look.is_front_lit`).

    Returns
    -------
    rodvision.detection.look.Look

    Raises
    ------
    InputError
        No rods are seen (a uniform photo, or noise alone).
    """
    image = checked_image(image)
    mask = checked_mask(mask, image.shape)
    front_lit = is_front_lit(image, mask) if front_lit is None else bool(front_lit)
    seen = working_image(image, front_lit)
    if diameter_px is None:
        diameter_px = estimate_rod_size_px(seen, mask)[0]
    return look_at_diameter(seen, mask, float(diameter_px), front_lit)


def _checked_min_score(min_score):
    """``min_score``, or ``MIN_SCORE`` when None; raise unless a number in [0, 1]."""
    if min_score is None:
        return MIN_SCORE
    if isinstance(min_score, bool) or not isinstance(min_score, (int, float)) or not 0.0 <= min_score <= 1.0:
        raise InputError(f"min_score: must be a number from 0 to 1, got {min_score!r}")
    return float(min_score)


def _given(value_px):
    return {"source": "given", "value_px": float(value_px), "spread_px": 0.0}
