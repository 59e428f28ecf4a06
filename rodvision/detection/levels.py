"""The brightness bounds of a rod's line, the background being 1 (the illumination divided out).

Fixed values suit photos whose rods pass a tenth of the light or more at their rims and whose
bright line, seen through the rod, is dimmer than the background; :meth:`Levels.of_look` sets
them from the look learned on the photo (:func:`rodvision.detection.detect.learn_look`).
"""

from dataclasses import dataclass

import numpy as np

from rodvision.detection.ridges import NATIVE_FROM_PX

#: A line this dark is not a rod's axis but the edge of an opaque region (a wall), which the
#: look at the dark bodies sees like a rod with a neighbour on one side.
MIN_LINE_LEVEL = 0.1
#: A line this bright is never a rod's line seen through the rod.
MAX_LINE_LEVEL = 0.95
#: With a learned look, a line darker than this fraction of the rods' darkest level (their
#: rims) is a wall's edge (a wall is opaque; a rod, however dark, is seen on its own level).
WALL_FRACTION = 0.5
#: Slits of background between rods are told from rods' lines by their level only where the
#: lines lie at least this far below the background (else both are as bright).
SLIT_MARGIN = 0.1


@dataclass(frozen=True)
class Levels:
    """Bounds on a rod's line level.

    Attributes
    ----------
    min_line : float
        Darker lines are walls' edges.
    max_line : float
        Brighter lines are slits of background between rods (infinite: slits are not told
        from lines by their level, the lines being as bright as the background).
    seams : bool
        Whether a line of the dark bodies between two brighter strips half a diameter to its
        sides is the seam between two rods (their bright lines): where a line shows, or the
        rods are thin (under ``ridges.NATIVE_FROM_PX``) and of kind "body" (a faint line the
        look did not make out: the bodies' look sees a pair side by side as one band, and its
        axis as the seam). Wider rods without a line, and silhouettes, are darker on their axis
        than at their edges, which would pass for seams beside a brighter axis.
    line_shows : bool
        Whether the look learned shows the rods' bright line (False for the fixed levels).
    """

    min_line: float = MIN_LINE_LEVEL
    max_line: float = MAX_LINE_LEVEL
    seams: bool = True
    line_shows: bool = False

    @classmethod
    def of_look(cls, look):
        """The bounds for a learned :class:`rodvision.detection.look.Look` (None: the fixed ones)."""
        if look is None:
            return cls()
        min_line = min(MIN_LINE_LEVEL, WALL_FRACTION * look.body_level)
        # Against the background of the normalised photo, 1: the learned background level is
        # the median of the brighter sides beside the rods, which in dense piles are neighbours.
        slits_told = look.line_level + SLIT_MARGIN < 1.0
        return cls(min_line=float(min_line), max_line=MAX_LINE_LEVEL if slits_told else np.inf,
                   seams=bool(look.line_shows or (look.kind == "body" and not look.diameter_px >= NATIVE_FROM_PX)),
                   line_shows=bool(look.line_shows))

    @property
    def tells_slits(self):
        """Whether slits are told from lines by their level."""
        return bool(np.isfinite(self.max_line))


DEFAULT = Levels()
