"""A randomised family of photo looks, and the photos of a rod table in any of them.

:func:`draw_look` draws every optics parameter of one photo from a seed and returns it as a flat,
JSON-able dict (a *look*); :func:`render_look_photo` renders a rod table in a look, with its exact
truth and frame. The family is meant to be at least as wide as the photos users take:

- ``line``: transparent rods, backlit: a body at 0.1 to 0.9 of the background across the width,
  dark rims, and a bright axial line 0.1 to 0.5 D wide (FWHM) peaking up to twice the background,
  fading at the cut ends or not;
- ``body``: dark bodies with a weak axial line or none;
- ``silhouette``: opaque rods (0 to 0.08 of the background), no line;
- ``front_lit``: rods lighter than a dark background, shaded towards their rims.

Each class draws rims from sharp to soft (the profile rises to the background over the outer part
of the radius). Every class draws the camera too: background 0.2 to 0.9 of full scale, Gaussian
blur of sigma 0 to 0.35 D, Poisson and read noise, 8 or 16 bit, JPEG quality 60 to 100 or none,
an illumination gradient up to 60 % and vignetting, dust specks and scratches, a camera rotation
of 0 to 5 degrees, and the framing: the whole cell with its walls and floor (``cell``), a window
that shows some of them (``partial``), or a window inside the pile that shows none (``inside``).

The cross-section of a rod is a generic profile of the normalised distance ``b`` from its axis
(0 on the axis, 1 at the rim), in units of the background: the body profile (body level, shading,
rim band, edge softness) plus the line (a Gaussian of the drawn FWHM). Both are drawn by the
anti-aliased rasteriser of :mod:`rodsim.rasterize`; only the line fades at the cut ends.
"""

import numpy as np

from rodsim import geometry, optics, rasterize, render
from rodsim.errors import InputError
from rodsim.frame import ImageFrame
from rodsim.rodtable import validate_rod_table

LOOK_CLASSES = ("line", "body", "silhouette", "front_lit")
"""The classes of look that :func:`draw_look` draws from (equally often)."""

FRAMINGS = ("cell", "partial", "inside")
"""Whole cell with walls and floor; a window showing some of them; a window inside the pile."""

FRAMING_WEIGHTS = (0.4, 0.3, 0.3)
"""How often :func:`draw_look` draws each framing."""

PROFILE_SAMPLES = 1025
"""Samples of each rod profile over 0 <= b <= 1 (the rasteriser interpolates linearly)."""

WINDOW_MARGIN_D = 0.5
"""A window that hides a wall or the floor keeps at least this far from it."""

INSIDE_TOP_FRACTION = 0.8
"""A window inside the pile stays below this fraction of the pile's height (its surface is ragged)."""

MIN_WINDOW_D = 12.0
"""Smallest side of a window, in D (less if the cell itself is smaller)."""

SHOWN_D = 0.5
"""A wall or the floor counts as shown when at least this much of its band is in the window."""

NOISE_STREAM, BLEMISH_STREAM = 1, 2
"""Sub-streams of the look's seed for the noise and for the dust and scratches."""

_RANGES = {
    # name: (low, high), inclusive; each a float parameter of a look
    "background_level": (0.05, 1.0),
    # levels in units of the background: a front-lit rod (up to 4) with a bright line (up to 1.4 times
    # it) goes past full scale on a dark background, and saturates there
    "body_level": (0.0, 10.0),
    "rim_level": (0.0, 10.0),
    "rim_width_r": (0.0, 1.0),
    "edge_softness_r": (0.0, 1.0),
    "shading": (0.0, 1.0),
    "line_peak": (0.0, 10.0),
    "line_fwhm_d": (0.01, 1.0),
    "line_end_fade_d": (0.0, 5.0),
    "wall_level": (0.0, 1.0),
    "blur_sigma_d": (0.0, 2.0),
    "photon_noise": (0.0, 0.5),
    "read_noise": (0.0, 0.5),
    "gradient": (0.0, 0.95),
    "gradient_angle_deg": (-360.0, 360.0),
    "vignetting": (0.0, 0.95),
    "rotation_deg": (-45.0, 45.0),
    "window_width_frac": (0.0, 1.0),
    "window_height_frac": (0.0, 1.0),
    "window_x_frac": (0.0, 1.0),
    "window_y_frac": (0.0, 1.0),
    "dust_per_1000_d2": (0.0, 1000.0),
    "dust_radius_max_d": (0.01, 5.0),
    "dust_contrast_max": (0.0, 1.0),
    "scratches_per_1000_d2": (0.0, 100.0),
    "scratch_width_max_d": (0.005, 1.0),
    "scratch_length_max_d": (0.1, 1000.0),
    "scratch_contrast_max": (0.0, 1.0),
}
_SHOWN_KEYS = ("show_left_wall", "show_right_wall", "show_floor")


def draw_look(seed, look_class=None):
    """Draw the optics of one photo from the family.

    Parameters
    ----------
    seed : int
        Non-negative; the same seed (and class) gives the same look.
    look_class : str, optional
        One of :data:`LOOK_CLASSES`; drawn from the seed when not given.

    Returns
    -------
    dict
        Flat and JSON-able: ``look_class``, ``seed``, the rod profile (``body_level``,
        ``rim_level``, ``rim_width_r``, ``edge_softness_r``, ``shading``, ``line_peak``,
        ``line_fwhm_d``, ``line_end_fade_d``; levels in units of the background), the camera
        (``background_level`` as a fraction of full scale, ``blur_sigma_d``, ``photon_noise``,
        ``read_noise``, ``gradient``, ``gradient_angle_deg``, ``vignetting``, ``bit_depth``,
        ``jpeg_quality`` or None, ``rotation_deg``), the framing (``framing``, ``show_left_wall``,
        ``show_right_wall``, ``show_floor``, ``window_*_frac``, ``wall_level``) and the blemishes
        (``dust_*``, ``scratch*``). See :func:`check_look` for what each may be.

    Examples
    --------
    >>> look = draw_look(3)
    >>> look == draw_look(3), look["look_class"] in LOOK_CLASSES
    (True, True)
    """
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"look seed: must be a non-negative integer, got {seed!r}")
    if look_class is not None and look_class not in LOOK_CLASSES:
        raise InputError(f"look class: must be one of {', '.join(LOOK_CLASSES)}, got {look_class!r}")
    rng = np.random.default_rng(int(seed))
    drawn_class = LOOK_CLASSES[rng.integers(len(LOOK_CLASSES))]
    look_class = look_class or drawn_class
    look = {"look_class": look_class, "seed": int(seed)}
    look.update(_CLASS_DRAWS[look_class](rng))
    look.update(_draw_camera(rng))
    look.update(_draw_framing(rng))
    look.update(_draw_blemishes(rng))
    return check_look(look)


def _draw_line(rng):
    """Transparent rods: a body, dark rims, and a bright axial line of any width and strength."""
    body = rng.uniform(0.1, 0.9)
    return {"background_level": rng.uniform(0.2, 0.9), "body_level": body, "rim_level": rng.uniform(0.02, body),
            "rim_width_r": rng.uniform(0.0, 0.4), "edge_softness_r": rng.uniform(0.0, 0.3), "shading": 0.0,
            "line_peak": rng.uniform(body + 0.15, 2.0), "line_fwhm_d": rng.uniform(0.1, 0.5),
            "line_end_fade_d": _maybe(rng, 0.5, 0.3, 1.5), "wall_level": rng.uniform(0.0, 0.3)}


def _draw_body(rng):
    """Dark bodies with a weak axial line, or none."""
    body = rng.uniform(0.1, 0.7)
    return {"background_level": rng.uniform(0.2, 0.9), "body_level": body, "rim_level": rng.uniform(0.02, body),
            "rim_width_r": rng.uniform(0.0, 0.4), "edge_softness_r": rng.uniform(0.0, 0.3), "shading": 0.0,
            "line_peak": body + _maybe(rng, 0.5, 0.02, 0.15), "line_fwhm_d": rng.uniform(0.1, 0.5),
            "line_end_fade_d": _maybe(rng, 0.5, 0.3, 1.5), "wall_level": rng.uniform(0.0, 0.3)}


def _draw_silhouette(rng):
    """Opaque rods: a silhouette from sharp to soft, no line."""
    body = rng.uniform(0.0, 0.08)
    return {"background_level": rng.uniform(0.3, 0.9), "body_level": body, "rim_level": body, "rim_width_r": 0.0,
            "edge_softness_r": rng.uniform(0.0, 0.3), "shading": 0.0, "line_peak": 0.0,
            "line_fwhm_d": rng.uniform(0.1, 0.5), "line_end_fade_d": 0.0, "wall_level": rng.uniform(0.0, 0.3)}


def _draw_front_lit(rng):
    """Rods lit from the front, lighter than a dark background, shaded towards their rims."""
    background = rng.uniform(0.2, 0.35)
    body = rng.uniform(1.8, min(4.0, 0.95 / background))
    return {"background_level": background, "body_level": body, "rim_level": body, "rim_width_r": 0.0,
            "edge_softness_r": rng.uniform(0.0, 0.3), "shading": rng.uniform(0.0, 0.7),
            "line_peak": body * (1.0 + _maybe(rng, 0.5, 0.1, 0.4)), "line_fwhm_d": rng.uniform(0.1, 0.5),
            "line_end_fade_d": 0.0, "wall_level": rng.uniform(0.0, 0.5)}


_CLASS_DRAWS = {"line": _draw_line, "body": _draw_body, "silhouette": _draw_silhouette, "front_lit": _draw_front_lit}


def _maybe(rng, chance, low, high):
    """0 with probability 1 - ``chance``, else uniform in [low, high] (the draw is made either way)."""
    value = rng.uniform(low, high)
    return value if rng.uniform() < chance else 0.0


def _draw_camera(rng):
    """Blur, noise, light fall-off, bit depth, JPEG and camera rotation, the same for every class."""
    bit_depth = 16 if rng.uniform() < 0.25 else 8
    quality = int(rng.integers(60, 101))
    return {"blur_sigma_d": rng.uniform(0.0, 0.35), "photon_noise": rng.uniform(0.0, 0.05),
            "read_noise": rng.uniform(0.0, 0.02), "gradient": rng.uniform(0.0, 0.6),
            "gradient_angle_deg": rng.uniform(0.0, 360.0), "vignetting": rng.uniform(0.0, 0.4),
            "bit_depth": bit_depth, "jpeg_quality": quality if bit_depth == 8 and rng.uniform() < 0.6 else None,
            "rotation_deg": rng.uniform(0.0, 5.0) * rng.choice([-1.0, 1.0])}


def _draw_framing(rng):
    """The framing, the walls it shows (partial: some but not all) and the window's size and place."""
    framing = FRAMINGS[rng.choice(len(FRAMINGS), p=FRAMING_WEIGHTS)]
    shown = {"cell": (True, True, True), "inside": (False, False, False)}.get(framing)
    partial = [(True, False, True), (False, True, True), (True, False, False), (False, True, False),
               (False, False, True), (True, True, False)]
    pick = partial[rng.integers(len(partial))]
    return {"framing": framing, **dict(zip(_SHOWN_KEYS, shown or pick)),
            "window_width_frac": rng.uniform(0.4, 0.9), "window_height_frac": rng.uniform(0.4, 0.9),
            "window_x_frac": rng.uniform(), "window_y_frac": rng.uniform()}


def _draw_blemishes(rng):
    """Densities (per 1000 D^2 of photo), sizes and contrasts of the dust specks and scratches."""
    return {"dust_per_1000_d2": rng.uniform(0.0, 20.0), "dust_radius_max_d": rng.uniform(0.1, 0.5),
            "dust_contrast_max": rng.uniform(0.0, 0.6), "scratches_per_1000_d2": rng.uniform(0.0, 2.0),
            "scratch_width_max_d": rng.uniform(0.03, 0.15), "scratch_length_max_d": rng.uniform(2.0, 40.0),
            "scratch_contrast_max": rng.uniform(0.0, 0.3)}


def check_look(look):
    """Validate a look (as :func:`draw_look` returns, or built by hand) and return it as plain values.

    Raises
    ------
    InputError
        A key is missing or unknown, or a value is out of range; the message names it.
    """
    if not isinstance(look, dict):
        raise InputError(f"look: must be a dict of optics parameters, got {type(look).__name__}")
    expected = {"look_class", "seed", "bit_depth", "jpeg_quality", "framing", *_SHOWN_KEYS, *_RANGES}
    missing, unknown = sorted(expected - set(look)), sorted(set(look) - expected)
    if missing or unknown:
        raise InputError(f"look: missing {missing or 'nothing'}, unknown {unknown or 'nothing'}")
    out = {}
    for name, (low, high) in _RANGES.items():
        value = look[name]
        if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise InputError(f"look {name}: must be a number, got {value!r}")
        if not low <= value <= high:
            raise InputError(f"look {name}: must be in [{low:g}, {high:g}], got {value!r}")
        out[name] = float(value)
    if look["look_class"] not in LOOK_CLASSES:
        raise InputError(f"look look_class: must be one of {', '.join(LOOK_CLASSES)}, got {look['look_class']!r}")
    seed = look["seed"]
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError(f"look seed: must be a non-negative integer, got {seed!r}")
    if look["bit_depth"] not in (8, 16) or isinstance(look["bit_depth"], bool):
        raise InputError(f"look bit_depth: must be 8 or 16, got {look['bit_depth']!r}")
    quality = look["jpeg_quality"]
    if quality is not None:
        if isinstance(quality, bool) or not isinstance(quality, (int, np.integer)) or not 1 <= quality <= 100:
            raise InputError(f"look jpeg_quality: must be None or an integer in [1, 100], got {quality!r}")
        if look["bit_depth"] != 8:
            raise InputError("look jpeg_quality: JPEG needs bit_depth 8")
    shown = tuple(look[key] for key in _SHOWN_KEYS)
    if not all(isinstance(value, (bool, np.bool_)) for value in shown):
        raise InputError(f"look {', '.join(_SHOWN_KEYS)}: must be true or false, got {shown!r}")
    framing = look["framing"]
    allowed = {"cell": all(shown), "inside": not any(shown), "partial": any(shown) and not all(shown)}
    if framing not in allowed:
        raise InputError(f"look framing: must be one of {', '.join(FRAMINGS)}, got {framing!r}")
    if not allowed[framing]:
        raise InputError(f"look framing: {framing!r} does not fit show_left_wall/show_right_wall/show_floor {shown}")
    out.update(look_class=look["look_class"], seed=int(seed), bit_depth=int(look["bit_depth"]),
               jpeg_quality=None if quality is None else int(quality), framing=framing,
               **{key: bool(value) for key, value in zip(_SHOWN_KEYS, shown)})
    return {name: out[name] for name in look}


def rod_profiles(look, samples=PROFILE_SAMPLES):
    """The cross-section of a rod in a look, in units of the background.

    Returns
    -------
    body, line : numpy.ndarray
        ``samples`` values at ``b = linspace(0, 1, samples)`` (distance from the axis over the
        radius): the body's transmission, and the line's excess over it (0 with no line).
    """
    b = np.linspace(0.0, 1.0, samples)
    body = look["body_level"] * (1.0 - look["shading"] + look["shading"] * np.sqrt(1.0 - b**2))
    body = body + (look["rim_level"] - body) * _ramp(b, look["rim_width_r"])
    body = body + (1.0 - body) * _ramp(b, look["edge_softness_r"])
    line_height = look["line_peak"] - body[0]
    sigma_b = look["line_fwhm_d"] / optics.FWHM_PER_SIGMA / 0.5  # the radius is 0.5 D
    line = max(line_height, 0.0) * np.exp(-0.5 * (b / sigma_b) ** 2)
    return body, line


def _ramp(b, width):
    """Smooth step from 0 to 1 over the outer ``width`` of the radius (0 everywhere when width is 0)."""
    if width <= 0:
        return np.zeros_like(b)
    t = np.clip((b - (1.0 - width)) / width, 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def render_look_photo(table, px_per_d, look, *, box_width_d=None, shape="rectangle", progress=False):
    """Render a rod table in a look, with its exact truth.

    Parameters
    ----------
    table : pandas.DataFrame
        Rod table (``x``, ``y``, ``angle_deg``, ``length``, ``diameter``; D units, y up).
    px_per_d : float
        Scale, pixels per D, in ``rodsim.render.PX_PER_D_RANGE``.
    look : dict
        As :func:`draw_look` returns (checked by :func:`check_look`).
    box_width_d : float, optional
        Cell width in D (walls at x = 0 and box_width_d, floor at y = 0); default the extent of
        the rods.
    shape : {"rectangle", "spherocylinder"}
    progress : bool
        Show a progress bar over the rods.

    Returns
    -------
    rodsim.render.Photo
        ``truth`` holds the rods whose centre lies in the photo, with pixel columns in its
        coordinates; ``frame`` maps it to the pile; ``meta`` has the look under ``look``, the
        window in the full view (``window_px``: row, column, rows, columns) and under
        ``walls_in_frame`` whether each wall and the floor shows.

    Raises
    ------
    InputError
        A bad table, scale, shape or look, or a cell too small for the window the look asks for.
    """
    table = validate_rod_table(table, source="rod table")
    look = check_look(look)
    low, high = render.PX_PER_D_RANGE
    if isinstance(px_per_d, bool) or not isinstance(px_per_d, (int, float, np.integer, np.floating)) \
            or not low <= px_per_d <= high:
        raise InputError(f"px_per_d: must be a number in [{low:g}, {high:g}], got {px_per_d!r}")
    shape_code = geometry.shape_code(shape)
    px_per_d = float(px_per_d)
    cell = render.cell_bounds_d(table, box_width_d, shape)
    full_frame, full_shape = render.image_frame(cell, px_per_d, look["rotation_deg"])
    row0, col0, rows, cols = _window(full_frame, full_shape, cell, look)
    frame = ImageFrame(px_per_d=px_per_d, origin_x_px=full_frame.origin_x_px - col0,
                       origin_y_px=full_frame.origin_y_px - row0, rotation_deg=full_frame.rotation_deg)
    shape_px = (rows, cols)
    seen = frame.add_pixel_columns(table)
    seen["angle_pile_deg"] = table["angle_deg"]
    inside = render.cell_coverage(frame, shape_px, cell)
    transmission = inside * _rods_transmission(seen, shape_px, shape_code, px_per_d, look, progress)
    transmission += (1.0 - inside) * np.float32(look["wall_level"])
    transmission *= _blemish_transmission(shape_px, px_per_d, look)
    light = optics.illumination(shape_px, look["gradient"], look["gradient_angle_deg"], look["vignetting"])
    image = optics.expose(
        transmission.astype(np.float32), light, blur_px=look["blur_sigma_d"] * optics.FWHM_PER_SIGMA * px_per_d,
        photon_noise=look["photon_noise"], read_noise=look["read_noise"], bit_depth=look["bit_depth"],
        jpeg_quality=look["jpeg_quality"], rng=np.random.default_rng([look["seed"], NOISE_STREAM]),
        background_level=look["background_level"], poisson=True,
    )
    in_frame = seen["x_px"].between(-0.5, cols - 0.5, inclusive="left") & \
        seen["y_px"].between(-0.5, rows - 0.5, inclusive="left")
    meta = {
        "look": look, "px_per_d": px_per_d, "box_width_d": box_width_d, "shape": shape, "cell_d": cell,
        "image_height_px": rows, "image_width_px": cols, "frame": frame.to_dict(),
        "window_px": [row0, col0, rows, cols], "full_view_px": list(full_shape),
        "walls_in_frame": _walls_in_frame(frame, shape_px, cell), "wall_d": render.WALL_D,
        "top_margin_d": render.TOP_MARGIN_D, "subsamples_per_side": rasterize.subsamples_per_side(px_per_d),
        "n_rods_table": len(table), "n_rods": int(in_frame.sum()),
    }
    return render.Photo(image=image, truth=seen[in_frame].reset_index(drop=True), frame=frame, meta=meta)


def _window(frame, shape_px, cell, look):
    """The window (row, column, rows, columns) of the full view that the look's framing shows."""
    rows, cols = shape_px
    if look["framing"] == "cell":
        return 0, 0, rows, cols
    m = WINDOW_MARGIN_D
    if look["framing"] == "inside":
        y_high = cell["y_floor"] + INSIDE_TOP_FRACTION * (cell["y_top"] - cell["y_floor"])
    else:
        y_high = cell["y_top"] + render.TOP_MARGIN_D
    # The largest upright box inside the turned region: the middle two of its corners' coordinates.
    corners_x, corners_y = frame.pile_to_pixel_xy(
        [cell["x_left"] + m, cell["x_right"] - m, cell["x_right"] - m, cell["x_left"] + m],
        [cell["y_floor"] + m, cell["y_floor"] + m, y_high, y_high])
    xs, ys = np.sort(corners_x), np.sort(corners_y)
    col_lo = 0 if look["show_left_wall"] else int(np.ceil(xs[1]))
    col_hi = cols if look["show_right_wall"] else int(np.floor(xs[2])) + 1
    row_lo = int(np.ceil(ys[1])) if look["framing"] == "inside" else 0
    row_hi = rows if look["show_floor"] else int(np.floor(ys[2])) + 1
    col0, width = _span(col_lo, col_hi, look["window_width_frac"], look["window_x_frac"], frame.px_per_d,
                        look["show_left_wall"], look["show_right_wall"])
    row0, height = _span(row_lo, row_hi, look["window_height_frac"], look["window_y_frac"], frame.px_per_d,
                         False, look["show_floor"])
    return row0, col0, height, width


def _span(low, high, size_frac, position_frac, px_per_d, keep_low, keep_high):
    """Start and length of a window side within [low, high) pixels, kept at either end if asked."""
    span = high - low
    if span < 2:
        raise InputError("look framing: the cell is too small for a window that hides its walls or floor")
    if keep_low and keep_high:
        return low, span
    length = min(span, max(int(round(size_frac * span)), int(np.ceil(MIN_WINDOW_D * px_per_d))))
    if keep_low:
        return low, length
    if keep_high:
        return high - length, length
    return low + int(round(position_frac * (span - length))), length


def _walls_in_frame(frame, shape_px, cell):
    """Whether at least :data:`SHOWN_D` of each wall band and of the floor band shows in the photo."""
    rows, cols = shape_px
    x_d, y_d = frame.pixel_to_pile_xy(np.array([0, cols - 1, cols - 1, 0]), np.array([0, 0, rows - 1, rows - 1]))
    return {"left_wall": bool(x_d.min() < cell["x_left"] - SHOWN_D),
            "right_wall": bool(x_d.max() > cell["x_right"] + SHOWN_D),
            "floor": bool(y_d.min() < cell["y_floor"] - SHOWN_D)}


def _rods_transmission(seen, shape_px, shape_code, px_per_d, look, progress):
    """Transmission of the rods over a background of 1 (float32; above 1 where rods are lighter).

    The kernel adds ``coverage - <profile>`` per pixel: the body pass gives 1 - body, the line
    pass (with the end fade) less a coverage pass takes the line off the absorbance.
    """
    from tqdm import tqdm

    absorbance = np.zeros(shape_px, dtype=np.float32)
    body, line = rod_profiles(look)
    has_line = bool(line.max() > 0.0)
    subsamples = rasterize.subsamples_per_side(px_per_d)
    rods = [seen[name].to_numpy(dtype=np.float64) for name in ("x_px", "y_px", "angle_deg", "length_px", "diameter_px")]
    with tqdm(total=len(seen), unit="rod", desc="rendering", disable=not progress) as bar:
        for start in range(0, len(seen), render.RODS_PER_BATCH):
            batch = [column[start:start + render.RODS_PER_BATCH] for column in rods]
            rasterize.add_rods(absorbance, *batch, shape_code, 1.0, 1.0 if body.max() > 0.0 else 0.0, body,
                               subsamples, 0.0)
            if has_line:
                rasterize.add_rods(absorbance, *batch, shape_code, 1.0, 1.0, line, subsamples, look["line_end_fade_d"])
                rasterize.add_rods(absorbance, *batch, shape_code, -1.0, 0.0, line, subsamples, 0.0)
            bar.update(len(batch[0]))
    return np.maximum(1.0 - absorbance, 0.0)


def _blemish_transmission(shape_px, px_per_d, look):
    """Dust specks (discs) and scratches (thin strips) on the plate: their transmission (float32).

    Each blemish is dark or light (negative absorbance), drawn by the same rasteriser as the rods;
    counts are Poisson with the look's densities per 1000 D^2 of photo.
    """
    rows, cols = shape_px
    rng = np.random.default_rng([look["seed"], BLEMISH_STREAM])
    area_d2 = rows * cols / px_per_d**2
    absorbance = np.zeros(shape_px, dtype=np.float32)
    subsamples = rasterize.subsamples_per_side(px_per_d)
    no_line = np.zeros(2)
    for kind, density, contrast_max in (("dust", look["dust_per_1000_d2"], look["dust_contrast_max"]),
                                        ("scratch", look["scratches_per_1000_d2"], look["scratch_contrast_max"])):
        count = rng.poisson(density * area_d2 / 1000.0)
        x_px, y_px = rng.uniform(0, cols, count), rng.uniform(0, rows, count)
        angle_deg = rng.uniform(-90.0, 90.0, count)
        contrast = contrast_max * rng.uniform(-0.5, 1.0, count)
        if kind == "dust":
            width_px = 2.0 * px_per_d * rng.uniform(0.02, look["dust_radius_max_d"], count)
            length_px, code = width_px, geometry.SPHEROCYLINDER
        else:
            width_px = px_per_d * rng.uniform(0.01, look["scratch_width_max_d"], count)
            length_px = px_per_d * rng.uniform(1.0, look["scratch_length_max_d"], count)
            code = geometry.shape_code("rectangle")
        for k in range(count):
            one = slice(k, k + 1)
            rasterize.add_rods(absorbance, x_px[one], y_px[one], angle_deg[one], length_px[one], width_px[one], code,
                               float(contrast[k]), 0.0, no_line, subsamples, 0.0)
    return np.maximum(1.0 - absorbance, 0.0)
