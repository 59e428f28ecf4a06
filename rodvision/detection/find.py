"""The detector proper, for a known rod size: candidates, scored, overlaps resolved.

On photos of thin rods the lines seen on the dark bodies are kept only where they add many rods
to those seen on the bright lines (:func:`bodies_help`), and not looked for where the look learned
says that every rod shows its line (:func:`lines_suffice`). With the size given, the rods on the
lines, with the bodies, and as opaque silhouettes are compared by how well they fill the photo's
dark area (:func:`best_filling`).
"""

import pandas as pd

from rodsim.errors import InputError
from rodvision.detection import ridges
from rodvision.detection.candidates import rod_candidates
from rodvision.detection.levels import Levels
from rodvision.detection.scoring import MIN_SCORE, score_candidates
from rodvision.detection.silhouette import dark_area, dark_area_agreement, find_silhouette_rods


#: The lines seen on the dark rod bodies are used only if with them this many times more rods
#: are found than on the bright lines alone (the lines are too weak to see on many rods); where
#: the lines show, the bodies add few rods, and some spurious ones.
BODY_GAIN = 1.4
#: ``BODY_GAIN`` when the rod length is known too (the length prior judges and places the
#: bodies' lines, see :func:`drop_overlaps`). On the photos of ``benchmarks/detect_accuracy.py
#: --full``, size given, the bodies find 1.14 to 1.52 times more rods than the lines on clean
#: photos at 3 px/D (where a thin rod half a pixel off the grid shows no line), 1.0 to 1.06 on
#: clean and typical ones at 5. (Without the length prior, as in the calibration's trials, this
#: gain would take the bodies at too small a trial diameter on 8 px/D photos.)
SIZED_BODY_GAIN = 1.15
#: On photos upsampled for the filter at most this many times (rods 4.9 px wide and more), the
#: look at the dark bodies is left out where the look learned has a bright line and saw a rod's
#: cross-section across at least ``LINES_SUFFICE_FRACTION`` as many bright lines as dark bodies
#: (:func:`lines_suffice`): there every rod shows its line, and the bodies add none (beside
#: silhouettes the lines seen are slits between rods, however many). On the photos of
#: ``benchmarks/detect_accuracy.py`` at 5 px/D, size given, the bodies found 1.00 to 1.04 times the
#: lines' rods where that ratio was 1.01 to 1.13 (clean, typical), 2.2 and 2.4 times where it
#: was 0.40 and 0.64 (hard). At 3 px/D (upsampled 3 times) they add rods at any ratio: a rod
#: half a pixel off the grid shows no line.
LINES_SUFFICE_ZOOM = 2.0
LINES_SUFFICE_FRACTION = 0.9

def find_rods(image, diameter_px, length_px=None, mask=None, look=None, min_score=MIN_SCORE, bodies_first=False):
    """The detector proper, for a known rod size (``length_px`` None: no length prior).

    ``look`` (:class:`rodvision.detection.look.Look`, None: the fixed levels of
    :mod:`rodvision.detection.levels`) sets the bounds of a rod's line level; where its kind is
    not "line", the rods are looked for on the dark bodies too at any width. The rods found so
    are kept where they are many more than on the lines alone (:func:`bodies_help`), or always
    with ``bodies_first``; without it, not looked for where :func:`lines_suffice`. ``min_score``
    is the least score of a rod kept.

    Returns the rod table of :class:`Detection` (``score`` included), plus a ``fill`` column.
    """
    on_lines, with_bodies = line_and_body_rods(image, diameter_px, length_px, mask, look, min_score,
                                               body_look=bodies_first or not lines_suffice(look))
    if bodies_first:
        return with_bodies
    gain = SIZED_BODY_GAIN if length_px else BODY_GAIN
    chosen = with_bodies if bodies_help(on_lines, with_bodies, gain) else on_lines
    if not length_px or look is None:
        return chosen
    tables = [on_lines, with_bodies] if with_bodies is not on_lines else [on_lines]
    # Without the pile region, the silhouette finder takes walls for rods; where every rod shows
    # its line, the rods are not opaque.
    if mask is not None and not lines_on_every_rod(look):
        try:
            tables.append(find_silhouette_rods(image, diameter_px, length_px, mask))
        except InputError:  # no dark bodies stand out: rods with a bright line only
            pass
    return chosen if len(tables) == 1 else best_filling(tables, image, diameter_px, mask, chosen)


def best_filling(tables, image, diameter_px, mask=None, default=None):
    """Of several rod tables found on one photo, the one whose rods fill its dark area best
    (:func:`rodvision.detection.silhouette.dark_area_agreement`): rods missed leave dark pixels
    bare, rods found twice (a rod's two rims taken for two rods) or on background cover pixels
    twice or light ones; ``default`` where the photo shows no dark area (rods lighter than the
    background at their middle only)."""
    try:
        dark = dark_area(image, diameter_px, mask)
    except InputError:
        return default
    scores = [dark_area_agreement(table, dark) for table in tables]
    return tables[max(range(len(tables)), key=scores.__getitem__)]


def line_and_body_rods(image, diameter_px, length_px=None, mask=None, look=None, min_score=MIN_SCORE, body_look=True):
    """The rods found on the bright lines alone, and those found with the dark bodies too
    (:func:`find_rods` keeps one of the two, see :func:`bodies_help`; the same table twice on
    photos of rods wide enough not to be looked at for bodies, unless ``look``'s kind is not
    "line"; or without ``body_look``, see :func:`rodvision.detection.candidates.rod_candidates`)."""
    candidates = rod_candidates(image, diameter_px, length_px, mask, bodies=look is not None and look.kind != "line",
                                body_look=body_look)
    body = candidates["look"] == "body" if "look" in candidates else pd.Series(False, index=candidates.index)
    levels = Levels.of_look(look)
    on_lines = score_candidates(candidates[~body], diameter_px, length_px, levels, min_score)
    return on_lines, score_candidates(candidates, diameter_px, length_px, levels, min_score) if body.any() else on_lines


def bodies_help(on_lines, with_bodies, gain=BODY_GAIN):
    """Whether the rods found with the dark bodies are to be kept: more than ``gain`` times as
    many as on the bright lines alone (``BODY_GAIN``, or ``SIZED_BODY_GAIN`` with a length prior)."""
    return len(with_bodies) > gain * len(on_lines)


def lines_suffice(look):
    """Whether the rods of a photo of ``look`` (None: unknown) are all seen on their bright lines, so
    that the look at the dark bodies can be left out (see ``LINES_SUFFICE_ZOOM``)."""
    return bool(lines_on_every_rod(look) and 1.0 < ridges.filter_zoom(look.diameter_px) <= LINES_SUFFICE_ZOOM)


def lines_on_every_rod(look):
    """Whether ``look`` (None: unknown) has a bright line, and a rod's cross-section was seen across
    at least ``LINES_SUFFICE_FRACTION`` as many bright lines as dark bodies."""
    return bool(look is not None and look.line_shows and look.n_line_axes >= LINES_SUFFICE_FRACTION * look.n_body_axes > 0)
