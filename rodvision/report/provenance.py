"""Which photos of a results folder show the same pile (photos of one pile are not independent).

A photo rendered by ``rodsim render`` has ``<stem>.render.json`` and ``<stem>.truth.csv`` beside
it. Two photos show the same pile when they share any of: the source table their render.json
names (by its content digest ``source_table_sha256``; by its path, normalised, only in files that
carry no digest), the ``pile`` it describes, or a truth table with the same rods (x, y, angle in D).
A summary row of ``rodvision analyze`` naming any of these counts too. Photos with none of this are taken as independent: nothing says otherwise.
"""

import hashlib
import json
import os
from pathlib import Path

import numpy as np

from rodsim.files import read_json

TRUTH_DECIMALS = 6  # truth tables are compared on x, y, angle_deg rounded to this many decimals


def _photo_path(recorded, results_dir):
    """The photo as recorded in summary.json: as given (absolute or from here), else from the
    results folder's parent (``rodvision analyze photos/*.png --out results/``); None if absent."""
    recorded = Path(recorded)
    for candidate in (recorded, Path(results_dir).parent / recorded):
        if candidate.with_suffix(".render.json").is_file() or candidate.with_suffix(".truth.csv").is_file():
            return candidate
    return None


def _render_keys(info):
    """Identity keys from a render.json or a summary row: its source table (the digest of its
    content, else the path as given to ``rodsim render``, normalised) and its pile."""
    keys = []
    if info.get("source_table_sha256"):
        keys.append(("source_table_sha256", str(info["source_table_sha256"])))
    elif info.get("source_table"):
        keys.append(("source_table", os.path.normpath(str(info["source_table"]))))
    if isinstance(info.get("pile"), dict):
        keys.append(("pile", json.dumps(info["pile"], sort_keys=True)))
    return keys


def _truth_key(truth_csv):
    """A digest of a truth table's rods (sorted, rounded), or None if it cannot be read."""
    import pandas as pd

    try:
        rods = pd.read_csv(truth_csv, usecols=["x", "y", "angle_deg"]).to_numpy(dtype=float)
    except (OSError, ValueError):
        return None
    rods = np.round(rods, TRUTH_DECIMALS)
    rods = rods[np.lexsort(rods.T[::-1])]
    return ("truth", hashlib.sha256(np.ascontiguousarray(rods).tobytes()).hexdigest())


def photo_keys(row, results_dir):
    """Every identity key of one photo's summary row (see the module doc)."""
    keys = _render_keys(row)
    photo = _photo_path(row["file"], results_dir) if row.get("file") else None
    if photo is not None:
        render_json = photo.with_suffix(".render.json")
        if render_json.is_file():
            try:
                keys += _render_keys(read_json(render_json))
            except (OSError, ValueError):
                pass
        truth = _truth_key(photo.with_suffix(".truth.csv")) if photo.with_suffix(".truth.csv").is_file() else None
        keys += [truth] if truth else []
    return keys


def pile_labels(rows, results_dir):
    """The pile each photo shows: photos sharing any identity key get one label.

    Parameters
    ----------
    rows : dict
        Photo stem -> its summary row (with ``file``).
    results_dir : str or Path

    Returns
    -------
    dict
        Photo stem -> label (the first stem, in sorted order, of the photos of that pile), or
        None for a photo with no identity key.
    """
    stems = sorted(rows)
    parent = {stem: stem for stem in stems}

    def root(stem):
        while parent[stem] != stem:
            stem = parent[stem]
        return stem

    owner, known = {}, set()
    for stem in stems:
        for key in photo_keys(rows[stem], results_dir):
            known.add(stem)
            if key in owner:
                a, b = sorted((root(owner[key]), root(stem)))
                parent[b] = a
            else:
                owner[key] = stem
    return {stem: root(stem) if stem in known else None for stem in stems}
