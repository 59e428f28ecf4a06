"""Where the pile is: the box, the free surface (a robust top envelope) and the bulk window.

The box has walls at x = 0 and x = ``box_width_d`` and its floor at y = 0 (all in D). The free
surface is derived from the rods themselves: the x range is cut into bins one rod length L
wide, each bin takes the highest rod top over it, and a 3-bin running median removes lone rods
sticking up. The bulk window is the rectangle at least ``margin_L`` lengths L from both walls,
the floor and the lowest point of that surface.
"""

from dataclasses import asdict, dataclass

import numpy as np
import shapely
from scipy.ndimage import median_filter

from rodsim.errors import InputError
from rodvision.measures.rods import rod_extents


@dataclass(frozen=True)
class Window:
    """An axis-aligned rectangle in pile coordinates (D)."""

    x_min: float
    x_max: float
    y_min: float
    y_max: float

    @property
    def is_empty(self):
        """True when the rectangle has no area (the pile is too small for it)."""
        return not (self.x_max > self.x_min and self.y_max > self.y_min)

    @property
    def area_d2(self):
        """Area in D^2 (0 when empty)."""
        return 0.0 if self.is_empty else (self.x_max - self.x_min) * (self.y_max - self.y_min)

    def contains(self, x, y):
        """Boolean array: which points (D) lie inside the window."""
        return (x >= self.x_min) & (x <= self.x_max) & (y >= self.y_min) & (y <= self.y_max)

    def polygon(self):
        """The window as a shapely polygon."""
        return shapely.box(self.x_min, self.y_min, self.x_max, self.y_max)

    def to_dict(self):
        """The four bounds as a plain dict, keys ``window_x_min`` ... in D."""
        return {f"window_{key}": value for key, value in asdict(self).items()}


@dataclass(frozen=True)
class FreeSurface:
    """The pile's top envelope: height ``height_d[k]`` over ``[edges_d[k], edges_d[k+1]]`` (D)."""

    edges_d: np.ndarray
    height_d: np.ndarray

    def region(self):
        """The pile region: the polygon between the floor, the walls and this surface."""
        top = np.column_stack([np.repeat(self.edges_d, 2)[1:-1], np.repeat(self.height_d, 2)])
        outline = np.vstack([[[self.edges_d[0], 0.0], [self.edges_d[-1], 0.0]], top[::-1]])
        return shapely.make_valid(shapely.Polygon(outline))


def box_width(rods, shape="rectangle", box_width_d=None):
    """The box width in D: ``box_width_d`` when known, else the rods' right-most extent.

    Raises
    ------
    InputError
        ``box_width_d`` is given but not a positive number.
    """
    if box_width_d is None:
        return float(rod_extents(rods, shape)[1].max())
    if not np.isfinite(box_width_d) or box_width_d <= 0:
        raise InputError(f"box_width_d: must be a positive number of D, got {box_width_d!r}")
    return float(box_width_d)


def free_surface(rods, width_d, shape="rectangle", bin_L=1.0):
    """The free surface of the pile from its rods, as a :class:`FreeSurface`.

    Parameters
    ----------
    rods : RodArrays
    width_d : float
        Box width in D.
    shape : {"rectangle", "spherocylinder"}
    bin_L : float
        Bin width in rod lengths L (the last bin ends at the right wall).
    """
    n_bins = max(1, int(np.ceil(width_d / (bin_L * rods.mean_length))))
    edges = np.linspace(0.0, width_d, n_bins + 1)
    x_lo, x_hi, _, y_hi = rod_extents(rods, shape)
    first = np.clip(np.searchsorted(edges, x_lo, side="right") - 1, 0, n_bins - 1)
    last = np.clip(np.searchsorted(edges, x_hi, side="left") - 1, 0, n_bins - 1)
    height = np.zeros(n_bins)
    spans = last - first + 1
    bins_of_rod = np.repeat(first, spans) + (np.arange(spans.sum()) - np.repeat(np.cumsum(spans) - spans, spans))
    np.maximum.at(height, bins_of_rod, np.repeat(y_hi, spans))
    if n_bins >= 3:
        height = median_filter(height, size=3, mode="nearest")
    return FreeSurface(edges_d=edges, height_d=height)


def bulk_window(surface, mean_length_d, margin_L=1.0):
    """The bulk window: ``margin_L`` lengths L inside the walls, the floor and the free surface.

    Returns
    -------
    Window
        Possibly empty (check :attr:`Window.is_empty`) when the pile is too small.
    """
    if not np.isfinite(margin_L) or margin_L < 0:
        raise InputError(f"margin_L: must be a non-negative number, got {margin_L!r}")
    margin = margin_L * mean_length_d
    return Window(
        x_min=float(surface.edges_d[0] + margin),
        x_max=float(surface.edges_d[-1] - margin),
        y_min=float(margin),
        y_max=float(surface.height_d.min() - margin),
    )
