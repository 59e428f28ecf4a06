"""The map between pile coordinates (D, y up) and image pixels (y down), both ways.

Pixel coordinates have their origin at the centre of the top-left pixel and y pointing down.
Pile coordinates are in rod diameters D with y up and y = 0 at the floor. ``angle_deg`` means
the same in both, as seen on the screen, so only a camera rotation changes it.
"""

from dataclasses import asdict, dataclass

import numpy as np

from rodsim.rodtable import normalize_angle_deg


@dataclass(frozen=True)
class ImageFrame:
    """Where a pile sits in an image.

    Parameters
    ----------
    px_per_d : float
        Scale: pixels per rod diameter D.
    origin_x_px, origin_y_px : float
        Pixel position of the pile point (0, 0): the floor at the left wall.
    rotation_deg : float
        Camera rotation: the pile appears turned counter-clockwise by this angle, as seen.
    """

    px_per_d: float
    origin_x_px: float
    origin_y_px: float
    rotation_deg: float = 0.0

    def to_dict(self):
        """The frame as a plain dict (for JSON files)."""
        return asdict(self)

    def pile_to_pixel_xy(self, x, y):
        """Pile coordinates (D) to pixel coordinates; arrays of any shape."""
        rho = np.deg2rad(self.rotation_deg)
        seen_x = np.asarray(x, dtype=float) * self.px_per_d
        seen_y = np.asarray(y, dtype=float) * self.px_per_d
        turned_x = seen_x * np.cos(rho) - seen_y * np.sin(rho)
        turned_y = seen_x * np.sin(rho) + seen_y * np.cos(rho)
        return self.origin_x_px + turned_x, self.origin_y_px - turned_y

    def pixel_to_pile_xy(self, x_px, y_px):
        """Pixel coordinates to pile coordinates (D); the inverse of :meth:`pile_to_pixel_xy`."""
        rho = np.deg2rad(self.rotation_deg)
        turned_x = np.asarray(x_px, dtype=float) - self.origin_x_px
        turned_y = self.origin_y_px - np.asarray(y_px, dtype=float)
        seen_x = turned_x * np.cos(rho) + turned_y * np.sin(rho)
        seen_y = -turned_x * np.sin(rho) + turned_y * np.cos(rho)
        return seen_x / self.px_per_d, seen_y / self.px_per_d

    def add_pixel_columns(self, table):
        """Return a copy of a rod table with ``x_px``, ``y_px``, ``length_px``, ``diameter_px``.

        ``angle_deg`` is turned by the camera rotation so that it stays the angle as seen.
        """
        out = table.copy()
        out["x_px"], out["y_px"] = self.pile_to_pixel_xy(table["x"], table["y"])
        out["length_px"] = table["length"] * self.px_per_d
        out["diameter_px"] = table["diameter"] * self.px_per_d
        out["angle_deg"] = normalize_angle_deg(table["angle_deg"] + self.rotation_deg)
        return out

    def add_pile_columns(self, table):
        """Return a copy of a table with pixel columns, with ``x``, ``y``, ``length``, ``diameter``.

        ``angle_deg`` is left as seen on the image when the frame has no rotation; otherwise the
        camera rotation is taken out of it.
        """
        out = table.copy()
        out["x"], out["y"] = self.pixel_to_pile_xy(table["x_px"], table["y_px"])
        out["length"] = table["length_px"] / self.px_per_d
        out["diameter"] = table["diameter_px"] / self.px_per_d
        out["angle_deg"] = normalize_angle_deg(table["angle_deg"] - self.rotation_deg)
        return out
