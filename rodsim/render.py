"""Synthetic backlit photos of a rod pile, with their exact ground truth.

:func:`render_photo` turns any rod table into the photo the reference experiment would take: a
bright background, each rod dark with a thin bright line along its axis (the rod is a cylindrical
lens, see :mod:`rodsim.optics`), the cell's walls and floor as dark bands, and above the pile a
margin of clear background. Every pixel is integrated over its area (:mod:`rodsim.rasterize`), so
edges and lines are anti-aliased at any angle and sub-pixel position. The truth table is the rod
table with its pixel columns in the coordinates of the image as written (camera rotation
included), made by :meth:`rodsim.frame.ImageFrame.add_pixel_columns`.

This is one camera and one kind of rod; :mod:`rodsim.looks` draws photos from a wide family of
looks (other rods, lights, cameras and framings) with the same rasteriser and truth.

Image layout (pile coordinates, D): the cell is ``x_left <= x <= x_right`` above the floor
``y = y_floor`` (from the pile's JSON, ``0 .. box_width`` and 0, or else from the extent of the
rods). The image shows ``WALL_D`` of wall on each side and of floor below, and ``TOP_MARGIN_D``
of clear cell above the highest rod point; with a camera rotation it is the bounding box of that
rectangle turned.
"""

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from rodsim import geometry, optics, rasterize
from rodsim.errors import InputError
from rodsim.files import atomic_output, write_json
from rodsim.frame import ImageFrame
from rodsim.rodtable import validate_rod_table, write_rod_table

WALL_D = 2.0
"""Width of the wall bands at each side and of the floor band below the cell, in D."""

TOP_MARGIN_D = 6.0
"""Clear cell shown above the highest point of any rod, in D."""

WALL_TRANSMISSION = 0.05
"""Fraction of the back light that the walls and floor pass (they show as dark bands)."""

PX_PER_D_RANGE = (2.0, 30.0)
MAX_IMAGE_PX = 60_000_000
RODS_PER_BATCH = 250  # rods drawn per call of the numba kernel (one step of the progress bar)

CONDITIONS = {
    "clean": {},
    "typical": {"photon_noise": 0.03, "blur_d": 0.3, "gradient": 0.3, "jpeg_quality": 85},
    "hard": {"photon_noise": 0.04, "blur_d": 0.3, "gradient": 0.5, "jpeg_quality": 75, "line_contrast": 0.4},
}
"""Named imaging conditions (keyword arguments of :func:`render_photo`), from clean to hard.

"noise 3 %" is ``photon_noise=0.03``: the clear background has a 3 % standard deviation; "blur
0.3 D" is ``blur_d=0.3``, the full width at half maximum of the point-spread function.
"""


@dataclass
class Photo:
    """A rendered photo and everything needed to check a detector against it.

    Attributes
    ----------
    image : numpy.ndarray
        2-D uint8 or uint16, exactly what :func:`write_photo` writes (JPEG artefacts included).
    truth : pandas.DataFrame
        The rod table with ``x_px``, ``y_px``, ``length_px``, ``diameter_px`` in image
        coordinates, ``angle_deg`` as seen in the image and ``angle_pile_deg`` as in the pile.
    frame : rodsim.frame.ImageFrame
        The map between pile and image coordinates.
    meta : dict
        Every imaging parameter, the cell and the image size.
    """

    image: np.ndarray
    truth: pd.DataFrame
    frame: ImageFrame
    meta: dict = field(default_factory=dict)


def render_photo(
    table,
    px_per_d=5.0,
    *,
    box_width_d=None,
    shape="rectangle",
    blur_d=0.0,
    photon_noise=0.0,
    read_noise=0.0,
    gradient=0.0,
    gradient_angle_deg=0.0,
    vignetting=0.0,
    line_contrast=0.85,
    rim_contrast=0.9,
    rotation_deg=0.0,
    jpeg_quality=None,
    bit_depth=8,
    seed=0,
    progress=False,
):
    """Render a backlit photo of a rod table, with its ground truth.

    Parameters
    ----------
    table : pandas.DataFrame
        Rod table (``x``, ``y``, ``angle_deg``, ``length``, ``diameter``; D units, y up).
    px_per_d : float
        Scale, pixels per rod diameter D, in [2, 30].
    box_width_d : float or None
        Cell width in D (walls at x = 0 and x = box_width_d, floor at y = 0). None: the cell is
        the extent of the rods.
    shape : {"rectangle", "spherocylinder"}
        Outline of the rods (``length`` is tip to tip for both).
    blur_d : float
        Optical blur: full width at half maximum of the Gaussian point-spread function, in D
        (sigma = blur_d / 2.355).
    photon_noise : float
        Shot-noise standard deviation at the background level, as a fraction of it (0.03 = 3 %);
        it scales as the square root of brightness.
    read_noise : float
        Brightness-independent noise standard deviation, as a fraction of the background level.
    gradient : float
        Illumination falls by this fraction across the image along ``gradient_angle_deg``.
    gradient_angle_deg : float
        Direction of the fall of light, counter-clockwise from the image's +x axis.
    vignetting : float
        Illumination falls by this fraction from the image centre to its corners.
    line_contrast : float
        Brightness the bright line gives back on the axis, as a fraction of (background - rim).
    rim_contrast : float
        Darkness of the rims: 1 - (rim brightness / background).
    rotation_deg : float
        Camera rotation: the pile appears turned counter-clockwise by this angle (|.| <= 45).
    jpeg_quality : int or None
        Pass the image through JPEG at this quality (1 to 100; 8-bit only).
    bit_depth : {8, 16}
        Of the image.
    seed : int
        Of the noise.
    progress : bool
        Show a tqdm progress bar over the rods.

    Returns
    -------
    Photo

    Raises
    ------
    InputError
        A bad table or a parameter out of range; the message names it.
    """
    table = validate_rod_table(table, source="rod table")
    settings = _checked_settings(
        px_per_d=px_per_d, box_width_d=box_width_d, shape=shape, blur_d=blur_d, photon_noise=photon_noise,
        read_noise=read_noise, gradient=gradient, gradient_angle_deg=gradient_angle_deg, vignetting=vignetting,
        line_contrast=line_contrast, rim_contrast=rim_contrast, rotation_deg=rotation_deg,
        jpeg_quality=jpeg_quality, bit_depth=bit_depth, seed=seed,
    )
    cell = cell_bounds_d(table, box_width_d, shape)
    frame, shape_px = image_frame(cell, px_per_d, rotation_deg)

    truth = frame.add_pixel_columns(table)
    truth["angle_pile_deg"] = table["angle_deg"]
    transmission = _transmission(truth, frame, shape_px, cell, settings, progress)
    light = optics.illumination(shape_px, gradient, gradient_angle_deg, vignetting)
    image = optics.expose(
        transmission, light, blur_px=blur_d * px_per_d, photon_noise=photon_noise, read_noise=read_noise,
        bit_depth=bit_depth, jpeg_quality=jpeg_quality, rng=np.random.default_rng(seed),
    )
    meta = {
        **settings,
        "cell_d": cell,
        "image_height_px": shape_px[0],
        "image_width_px": shape_px[1],
        "frame": frame.to_dict(),
        "wall_d": WALL_D,
        "top_margin_d": TOP_MARGIN_D,
        "background_level": optics.BACKGROUND_LEVEL,
        "refractive_index": optics.REFRACTIVE_INDEX,
        "subsamples_per_side": rasterize.subsamples_per_side(px_per_d),
        "n_rods": len(table),
    }
    return Photo(image=image, truth=truth, frame=frame, meta=meta)


def write_photo(photo, png_path):
    """Write ``photo.image`` to ``png_path``, with ``<stem>.truth.csv`` and ``<stem>.render.json``.

    Each file is written atomically; the image comes last, so a photo on disk always has its truth.

    Returns
    -------
    dict
        The three paths written, under keys ``image``, ``truth``, ``meta``.
    """
    import cv2

    png_path = Path(png_path)
    if png_path.suffix.lower() != ".png":
        raise InputError(f"{png_path}: the photo must be written as .png (lossless; JPEG artefacts are in the pixels)")
    stem = png_path.with_suffix("")
    paths = {"image": png_path, "truth": Path(f"{stem}.truth.csv"), "meta": Path(f"{stem}.render.json")}
    write_rod_table(photo.truth, paths["truth"])
    write_json(paths["meta"], photo.meta)
    with atomic_output(png_path) as tmp:
        if not cv2.imwrite(str(tmp), photo.image):
            raise InputError(f"{png_path}: could not write the image")
    return paths


_NUMBER_RANGES = {
    "px_per_d": (lambda v: PX_PER_D_RANGE[0] <= v <= PX_PER_D_RANGE[1], "in [{:g}, {:g}]".format(*PX_PER_D_RANGE)),
    "box_width_d": (lambda v: v > 0, "positive"),
    "blur_d": (lambda v: 0 <= v <= 10, "in [0, 10]"),
    "photon_noise": (lambda v: 0 <= v <= 1, "in [0, 1]"),
    "read_noise": (lambda v: 0 <= v <= 1, "in [0, 1]"),
    "gradient": (lambda v: 0 <= v < 1, "in [0, 1)"),
    "gradient_angle_deg": (np.isfinite, "finite"),
    "vignetting": (lambda v: 0 <= v < 1, "in [0, 1)"),
    "line_contrast": (lambda v: 0 <= v <= 1, "in [0, 1]"),
    "rim_contrast": (lambda v: 0 <= v <= 1, "in [0, 1]"),
    "rotation_deg": (lambda v: abs(v) <= 45, "in [-45, 45]"),
}
"""Each numeric imaging setting: the test it must pass, and how to say it in an error."""


def _checked_settings(**settings):
    """Return the imaging settings as plain Python values, or raise InputError naming the bad one."""
    for name, (is_valid, allowed) in _NUMBER_RANGES.items():
        value = settings[name]
        if value is None and name == "box_width_d":
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InputError(f"{name}: must be a number, got {value!r}")
        if not is_valid(value):
            raise InputError(f"{name}: must be {allowed}, got {value!r}")
    geometry.shape_code(settings["shape"])
    if settings["bit_depth"] not in (8, 16):
        raise InputError(f"bit_depth: must be 8 or 16, got {settings['bit_depth']!r}")
    quality = settings["jpeg_quality"]
    if quality is not None:
        if settings["bit_depth"] != 8:
            raise InputError("jpeg_quality: JPEG needs bit_depth 8")
        if isinstance(quality, bool) or not isinstance(quality, (int, np.integer)) or not 1 <= quality <= 100:
            raise InputError(f"jpeg_quality: must be an integer in [1, 100], got {quality!r}")
    if isinstance(settings["seed"], bool) or not isinstance(settings["seed"], (int, np.integer)):
        raise InputError(f"seed: must be an integer, got {settings['seed']!r}")
    return {name: (value.item() if isinstance(value, np.generic) else value) for name, value in settings.items()}


def _rod_half_extents_d(table, shape):
    """Half-extents in x and y of each rod's outline (D), from :func:`rodsim.geometry.half_extents_of_all`."""
    return geometry.half_extents_of_all(
        np.deg2rad(table["angle_deg"].to_numpy(dtype=np.float64)), table["length"].to_numpy(dtype=np.float64),
        table["diameter"].to_numpy(dtype=np.float64), geometry.shape_code(shape),
    )


def cell_bounds_d(table, box_width_d, shape):
    """The cell and the top of the pile in D: dict with x_left, x_right, y_floor, y_top."""
    if table.empty:
        if box_width_d is None:
            raise InputError("rod table: no rods, and no box width to size the cell")
        return {"x_left": 0.0, "x_right": float(box_width_d), "y_floor": 0.0, "y_top": 0.0}
    half_x, half_y = _rod_half_extents_d(table, shape)
    x, y = table["x"].to_numpy(), table["y"].to_numpy()
    y_top = float(np.max(y + half_y))
    if box_width_d is not None:
        return {"x_left": 0.0, "x_right": float(box_width_d), "y_floor": 0.0, "y_top": max(y_top, 0.0)}
    return {"x_left": float(np.min(x - half_x)), "x_right": float(np.max(x + half_x)),
            "y_floor": float(np.min(y - half_y)), "y_top": y_top}


def image_frame(cell, px_per_d, rotation_deg):
    """The frame and the image shape (rows, cols) that show the cell with its walls and margin."""
    corners_x = np.array([cell["x_left"] - WALL_D, cell["x_right"] + WALL_D])
    corners_y = np.array([cell["y_floor"] - WALL_D, cell["y_top"] + TOP_MARGIN_D])
    corner_x, corner_y = np.meshgrid(corners_x, corners_y)
    rho = np.deg2rad(rotation_deg)
    seen_x = px_per_d * (corner_x * np.cos(rho) - corner_y * np.sin(rho))
    seen_y = px_per_d * (corner_x * np.sin(rho) + corner_y * np.cos(rho))
    cols = int(round(seen_x.max() - seen_x.min()))
    rows = int(round(seen_y.max() - seen_y.min()))
    if rows * cols > MAX_IMAGE_PX:
        raise InputError(f"px_per_d: a {cols} x {rows} image is too large (limit {MAX_IMAGE_PX} pixels)")
    frame = ImageFrame(px_per_d=float(px_per_d), origin_x_px=float(-seen_x.min() - 0.5),
                       origin_y_px=float(seen_y.max() - 0.5), rotation_deg=float(rotation_deg))
    return frame, (rows, cols)


def _transmission(truth, frame, shape_px, cell, settings, progress):
    """Pixel-integrated fraction of the back light passed by the cell and its rods (float32)."""
    from tqdm import tqdm

    absorbance = np.zeros(shape_px, dtype=np.float32)
    rods = [truth[name].to_numpy(dtype=np.float64)
            for name in ("x_px", "y_px", "angle_deg", "length_px", "diameter_px")]
    profile = optics.line_profile()
    with tqdm(total=len(truth), unit="rod", desc="rendering", disable=not progress) as bar:
        for start in range(0, len(truth), RODS_PER_BATCH):
            batch = slice(start, start + RODS_PER_BATCH)
            rasterize.add_rods(
                absorbance, *(column[batch] for column in rods), geometry.shape_code(settings["shape"]),
                float(settings["rim_contrast"]), float(settings["line_contrast"]), profile,
                rasterize.subsamples_per_side(frame.px_per_d), rasterize.END_FADE_DIAMETERS,
            )
            bar.update(len(rods[0][batch]))
    rods_pass = np.clip(1.0 - absorbance, 0.0, 1.0)
    inside = cell_coverage(frame, shape_px, cell)
    return (inside * rods_pass + (1.0 - inside) * WALL_TRANSMISSION).astype(np.float32)


def cell_coverage(frame, shape_px, cell):
    """Fraction of each pixel inside the cell (between the walls, above the floor), float32."""
    rows, cols = shape_px
    # The pile coordinates are linear in (column, row): add a row term and a column term.
    x_col, y_col = (np.asarray(v, dtype=np.float32) for v in frame.pixel_to_pile_xy(np.arange(cols), 0.0))
    x_row, y_row = (np.asarray(v, dtype=np.float32) for v in frame.pixel_to_pile_xy(0.0, np.arange(rows)))
    x_d = x_col[None, :] + (x_row - x_row[0])[:, None]
    y_d = y_col[None, :] + (y_row - y_row[0])[:, None]
    normal_rad = np.deg2rad(frame.rotation_deg)
    coverage = rasterize.box_filtered_step((x_d - cell["x_left"]) * frame.px_per_d, normal_rad)
    coverage *= rasterize.box_filtered_step((cell["x_right"] - x_d) * frame.px_per_d, normal_rad)
    coverage *= rasterize.box_filtered_step((y_d - cell["y_floor"]) * frame.px_per_d, normal_rad)
    return coverage
