"""The rod table: the one currency between simulation, rendering, detection and measures.

A rod table is a :class:`pandas.DataFrame`, one row a rod, with the columns of
``docs/contracts.md``:

=============  ===========================================================================
``x``, ``y``   centre in rod diameters D; x to the right, y **up**, y = 0 at the floor and
               x = 0 at the left wall
``angle_deg``  in (-90, 90], counter-clockwise from horizontal as seen (rising to the right
               is positive)
``length``     tip to tip, in D (so alpha = length / diameter)
``diameter``   in D (1 for a simulated pile)
=============  ===========================================================================

Tables that come from or describe an image also carry ``x_px``, ``y_px`` (centre in pixels,
origin at the centre of the top-left pixel, y **down**), ``length_px`` and ``diameter_px``.
Extra columns are kept; these are never renamed. On disk a rod table is CSV with a header row;
a pile's parameters (its box among them) live in the JSON file of the same stem beside it.
"""

from pathlib import Path

import numpy as np
import pandas as pd

from rodsim.errors import InputError
from rodsim.files import atomic_output, read_json

PILE_COLUMNS = ("x", "y", "angle_deg", "length", "diameter")
PIXEL_COLUMNS = ("x_px", "y_px", "length_px", "diameter_px")


def normalize_angle_deg(angle_deg):
    """Fold angles (degrees, any range) into (-90, 90], the rod-table convention."""
    folded = np.mod(np.asarray(angle_deg, dtype=float) + 90.0, 180.0) - 90.0
    return np.where(folded == -90.0, 90.0, folded)


def validate_rod_table(table, source="rod table", require_pixels=False):
    """Check a rod table against the contract and return it with float columns.

    Parameters
    ----------
    table : pandas.DataFrame
        The table to check.
    source : str
        What to call the table in error messages (usually its file name).
    require_pixels : bool
        Also require the pixel columns.

    Returns
    -------
    pandas.DataFrame
        A copy with the contract columns as float64; extra columns untouched.

    Raises
    ------
    InputError
        A column is missing or not numeric, a value is not finite, a length or diameter is not
        positive, or an angle lies outside (-90, 90].
    """
    if not isinstance(table, pd.DataFrame):
        raise InputError(f"{source}: expected a pandas DataFrame, got {type(table).__name__}")
    required = PILE_COLUMNS + (PIXEL_COLUMNS if require_pixels else ())
    missing = [name for name in required if name not in table.columns]
    if missing:
        raise InputError(f"{source}: missing column(s) {', '.join(missing)}")
    table = table.copy()
    for name in required:
        values = pd.to_numeric(table[name], errors="coerce")
        if values.isna().any() or not np.isfinite(values.to_numpy(dtype=float)).all():
            row = int(np.flatnonzero(~np.isfinite(values.to_numpy(dtype=float)))[0])
            raise InputError(f"{source}: column {name} has a missing or non-numeric value in row {row + 1}")
        table[name] = values.astype(float)
    for name in ("length", "diameter") + (("length_px", "diameter_px") if require_pixels else ()):
        if (table[name] <= 0).any():
            raise InputError(f"{source}: column {name} must be positive")
    angles = table["angle_deg"].to_numpy()
    if ((angles <= -90.0) | (angles > 90.0)).any():
        raise InputError(f"{source}: angle_deg must lie in (-90, 90]")
    return table


def read_rod_table(path, require_pixels=False):
    """Read a rod table from CSV and validate it.

    Raises
    ------
    InputError
        The file is missing, unreadable, empty, not CSV, or breaks the contract; the message
        names the file.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    try:
        table = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        raise InputError(f"{path}: file is empty") from None
    except (pd.errors.ParserError, UnicodeDecodeError, OSError) as exc:
        raise InputError(f"{path}: not a readable CSV rod table ({str(exc).splitlines()[0]})") from None
    if table.empty:
        raise InputError(f"{path}: rod table has no rows")
    return validate_rod_table(table, source=str(path), require_pixels=require_pixels)


def write_rod_table(table, path):
    """Write a rod table as CSV with a header row, atomically."""
    with atomic_output(path) as tmp:
        table.to_csv(tmp, index=False, float_format="%.10g")


def read_pile_meta(table_path):
    """Return the parameters JSON beside a rod table (``pile.csv`` -> ``pile.json``), or None."""
    meta_path = Path(table_path).with_suffix(".json")
    return read_json(meta_path) if meta_path.is_file() else None


def pile_cell(meta, source="pile JSON"):
    """The cell width (D) and rod shape that a pile's parameters record.

    Every reader of a pile's JSON (render, measure, sweep, report) takes the cell from here, by
    one rule: ``box_width`` (in D, as ``rodsim pile`` writes it) or None when it is absent, and
    ``shape`` or ``"rectangle"`` when it is absent.

    Parameters
    ----------
    meta : dict or None
        The parameters, as :func:`read_pile_meta` returns them (None: no JSON).
    source : str
        What to name in an error message (the JSON's path).

    Returns
    -------
    box_width_d : float or None
    shape : str

    Raises
    ------
    InputError
        ``box_width`` is not a positive number, or ``shape`` is not a known shape.
    """
    from rodsim.geometry import SHAPES

    meta = meta or {}
    box_width_d = meta.get("box_width")
    if box_width_d is not None:
        try:
            box_width_d = float(box_width_d)
        except (TypeError, ValueError):
            box_width_d = float("nan")
        if not box_width_d > 0 or not np.isfinite(box_width_d):
            raise InputError(f"{source}: box_width must be a positive number of D, not {meta['box_width']!r}")
    shape = meta.get("shape", "rectangle")
    if shape not in SHAPES:
        raise InputError(f"{source}: shape must be one of {', '.join(SHAPES)}, not {shape!r}")
    return box_width_d, shape
