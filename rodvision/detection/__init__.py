"""From photos to rod tables: load a photo, find the cell and the pile in it, find the rods.

The stages, one module each, depend on one another one way only::

    imageio (load_photo)        pile_region (find_cell, find_pile_region)
    inputs ── ridges ── segments ── refine ── candidates ── overlaps ── scoring ── find
                                              levels ──┘                calibrate ──┘    │
                                  look (learn_look) ── detect (detect_rods) ─────────────┘
    matching (match_rods: a detected table against the truth)   overlay (draw_overlay)

:func:`detect_rods` is the entry point: it calibrates the rod size when not given
(:mod:`~rodvision.detection.calibrate`) and finds the rods at that size
(:mod:`~rodvision.detection.find`).
"""

from rodvision.detection.detect import Detection, detect_rods
from rodvision.detection.imageio import Photo, load_photo
from rodvision.detection.matching import Matching, detection_scores, match_rods
from rodvision.detection.overlay import draw_overlay, write_overlay
from rodvision.detection.pile_region import Cell, PileRegion, find_cell, find_pile_region

__all__ = ["Cell", "Detection", "Matching", "Photo", "PileRegion", "detect_rods", "detection_scores", "draw_overlay",
           "find_cell", "find_pile_region", "load_photo", "match_rods", "write_overlay"]
