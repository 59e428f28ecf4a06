"""From photos to rod tables: load a photo, find the cell and the pile in it, find the rods.

The stages, one module each, import one another one way only: a module imports only modules of
the rows above its own::

    inputs, windows, order_stats, ridges   checked inputs; the busiest window; order statistics; the ridge filter
    levels, segments                       the bounds of a rod's line levels; ridge points into straight segments
    refine                                 segments chained, cut into rods and fitted
    candidates, overlaps                   the stages above over looks and tiles; lines that would overlap
    scoring                                each rod scored, weak ones and slits of background dropped
    silhouette                             opaque rods, from their edges and bands
    find, look                             the rods at a known size; the polarity and the look at a known diameter
    calibrate                              the rod size from the photo
    detect (detect_rods, learn_look)       polarity, size, look, then the rods

and beside them imageio (load_photo), pile_region (find_cell, find_pile_region), matching
(match_rods: a detected table against the truth) and overlay (draw_overlay).

:func:`detect_rods` is the entry point: it calibrates the rod size when not given
(:mod:`~rodvision.detection.calibrate`) and finds the rods at that size
(:mod:`~rodvision.detection.find`).
"""

from rodvision.detection.detect import Detection, detect_rods, learn_look
from rodvision.detection.imageio import Photo, load_photo
from rodvision.detection.matching import Matching, detection_scores, match_rods
from rodvision.detection.overlay import draw_overlay, write_overlay
from rodvision.detection.pile_region import Cell, PileRegion, find_cell, find_pile_region

__all__ = ["Cell", "Detection", "Matching", "Photo", "PileRegion", "detect_rods", "detection_scores", "draw_overlay",
           "find_cell", "find_pile_region", "learn_look", "load_photo", "match_rods", "write_overlay"]
