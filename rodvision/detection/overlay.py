"""Overlay PNGs: the detected rods drawn on the photo, coloured by angle, for a check at a glance.

Each rod is a line from tip to tip along its fitted axis, as thick as a third of its diameter (at
least one pixel), in a colour that goes once round the hue circle over the angle range
(-90, 90] (so rods at -89 and +89 degrees, nearly parallel, get nearly the same colour). The
photo is shown in grey, dimmed so that the colours stand out; the inner edges of the cell
(walls and floor) are drawn as thin white lines; a legend strip in the top-left corner maps
colour to angle.
"""

import numpy as np

from rodsim.files import atomic_output

DIM = 0.6
"""Brightness the photo keeps under the overlay."""
LEGEND_ANGLES_DEG = (-90, -45, 0, 45, 90)


def angle_colours_bgr(angle_deg):
    """Colours (uint8 BGR rows) for angles in degrees: one turn of the hue circle per 180 degrees."""
    import cv2

    hue = np.mod(np.asarray(angle_deg, dtype=float) + 90.0, 180.0)  # OpenCV hue runs 0 .. 180
    hsv = np.stack([hue, np.full_like(hue, 255.0), np.full_like(hue, 255.0)], axis=-1).astype(np.uint8)
    return cv2.cvtColor(hsv.reshape(-1, 1, 3), cv2.COLOR_HSV2BGR).reshape(-1, 3)


def _rod_tips_px(rods):
    """Both tips of each rod in pixels: arrays (x0, y0, x1, y1)."""
    theta = np.deg2rad(rods["angle_deg"].to_numpy(dtype=float))
    half = 0.5 * rods["length_px"].to_numpy(dtype=float)
    x, y = rods["x_px"].to_numpy(dtype=float), rods["y_px"].to_numpy(dtype=float)
    dx, dy = half * np.cos(theta), -half * np.sin(theta)  # y down in pixels
    return x - dx, y - dy, x + dx, y + dy


def _draw_legend(canvas):
    """A colour strip with angle labels in the top-left corner."""
    import cv2

    width, height, margin = 180, 12, 8
    angles = np.linspace(-90.0, 90.0, width)
    strip = angle_colours_bgr(angles).reshape(1, width, 3).repeat(height, axis=0)
    rows, cols = canvas.shape[:2]
    if rows < 3 * height + 2 * margin or cols < width + 2 * margin:
        return
    canvas[margin : margin + height, margin : margin + width] = strip
    for angle in LEGEND_ANGLES_DEG:
        x = margin + int(round((angle + 90.0) / 180.0 * (width - 1)))
        label = f"{angle:+d}" if angle else "0"
        cv2.putText(canvas, label, (max(x - 10, 1), margin + 2 * height + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 1, cv2.LINE_AA)
    cv2.putText(canvas, "angle (deg)", (margin + width + 6, margin + height), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 1, cv2.LINE_AA)


def draw_overlay(image, rods, cell=None):
    """Draw rods on a grey photo.

    Parameters
    ----------
    image : numpy.ndarray
        2-D grey photo in [0, 1].
    rods : pandas.DataFrame
        Rods with ``x_px``, ``y_px``, ``angle_deg``, ``length_px``, ``diameter_px``.
    cell : rodvision.detection.pile_region.Cell, optional
        If given, the walls and the floor it found are drawn (white lines); sides it did not see are not.

    Returns
    -------
    numpy.ndarray
        (rows, cols, 3) uint8 BGR image.
    """
    import cv2

    grey = np.clip(np.asarray(image, dtype=np.float32) * (255.0 * DIM), 0, 255).astype(np.uint8)
    canvas = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    shift = 4  # sub-pixel drawing: coordinates in 1/16 pixel
    scale = 1 << shift
    if cell is not None:
        for (start, end), name in zip(cell.edges_px(), ("left_wall", "right_wall", "floor")):
            if not cell.found[name]:  # a side not seen in the photo is not drawn
                continue
            p0 = tuple(int(round(v * scale)) for v in start)
            p1 = tuple(int(round(v * scale)) for v in end)
            cv2.line(canvas, p0, p1, (255, 255, 255), 1, cv2.LINE_AA, shift)
    if len(rods):
        colours = angle_colours_bgr(rods["angle_deg"]).tolist()
        thickness = np.maximum(1, np.round(rods["diameter_px"].to_numpy(dtype=float) / 3.0)).astype(int).tolist()
        # np.round rounds half to even, as round() does: the same points, without a loop of rounding
        tips = np.round(np.column_stack(_rod_tips_px(rods)) * scale).astype(int).tolist()
        for (x0, y0, x1, y1), colour, width in zip(tips, colours, thickness):
            cv2.line(canvas, (x0, y0), (x1, y1), colour, width, cv2.LINE_AA, shift)
    _draw_legend(canvas)
    return canvas


def write_overlay(path, canvas):
    """Write an overlay image (as from :func:`draw_overlay`) to a PNG file, atomically.

    The PNG is stored without deflate compression or row filters: the dimmed photo's noise
    barely compresses, and deflating it takes about five times as long as the rest of the
    writing (docs/decisions.md). The pixels are the same either way.
    """
    import cv2

    stored = [cv2.IMWRITE_PNG_COMPRESSION, 0, cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_NONE]
    with atomic_output(path) as tmp:
        if not cv2.imwrite(str(tmp), canvas, stored):
            raise OSError(f"{path}: could not write the overlay image")
