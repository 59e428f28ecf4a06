"""Photo in, rod table and pile measures out: one photo, or a batch with a summary.

:func:`analyze_photo` loads a photo (:mod:`rodvision.detection.imageio`), finds the cell
(:mod:`rodvision.detection.pile_region`), detects the rods inside it (:func:`rodvision.detection.detect_rods`,
which also calibrates the rod diameter and length unless they are given), adds the pile
columns through the photo's :class:`~rodsim.frame.ImageFrame` (origin at the floor at the left
wall, y up, in calibrated diameters D; where the photo shows no left wall or no floor, its left
or bottom edge: a photo inside the pile is a window of it, origin at its lower-left corner) and
measures the pile (:func:`rodvision.measures.measure_pile`; the box width is the photo's where
it shows no walls, so the measures that need walls or floor are relative to the window, as the
summary's ``x_from``, ``y_from`` and ``box_width_from`` say). The camera rotation comes from the
walls and floor seen (0 with none seen, ``rotation_found`` false), or is given.

:func:`analyze_batch` does that for many photos (serially, or on Dask through
:func:`rodsim.tasks.map_tasks`) and writes, per photo ``P`` in the output folder,
``P.rods.csv``, ``P.overlay.png`` and ``P.voids.csv``, and for the batch ``summary.csv`` and
``summary.json``. A photo that fails leaves none of its files behind (stale ones from an earlier
run are removed) and is listed with its one-line reason.
"""

import functools
import math
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from rodsim.errors import InputError
from rodsim.files import atomic_output, ensure_output_folder, write_json
from rodsim.rodtable import PILE_COLUMNS, PIXEL_COLUMNS, write_rod_table

OUTPUT_SUFFIXES = (".rods.csv", ".overlay.png", ".voids.csv")
PHOTO_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff")


@dataclass
class PhotoAnalysis:
    """Everything :func:`analyze_photo` found in one photo.

    Attributes
    ----------
    path : pathlib.Path
    image : numpy.ndarray
        The grey photo in [0, 1], float32 (as every step of the analysis reads it).
    photo_info : dict
        How the photo was read (bit depth, original shape, colour conversion).
    rods : pandas.DataFrame
        One row a rod: pile columns ``x``, ``y``, ``angle_deg``, ``length``, ``diameter`` (D; the
        angle in the pile, camera rotation taken out), pixel columns ``x_px``, ``y_px``,
        ``length_px``, ``diameter_px``, ``angle_seen_deg`` (the angle as seen on the photo), then
        ``score`` and any other column of the detector.
    region : rodvision.detection.pile_region.PileRegion
    diameter_px, length_px : float
        The calibration used.
    diameter_source, length_source : {"auto", "given"}
    calibration : dict
        The detector's calibration details (``diameter`` and ``length``, each with its
        ``spread_px``).
    measures : rodvision.measures.PileMeasures
        The scalars and the voids that analyze writes; its ``curves`` are empty (measured
        without them: ``rodvision measure`` on the rod table gives them).
    """

    path: Path
    image: np.ndarray
    photo_info: dict
    rods: pd.DataFrame
    region: object
    diameter_px: float
    length_px: float
    diameter_source: str
    length_source: str
    calibration: dict
    measures: object


def _checked_size_px(value, name):
    """A given size in pixels as a float (None: calibrate from the photo), checked as the
    detector checks it (:func:`rodvision.detection.inputs.check_size_px`) before any photo is read."""
    from rodvision.detection.inputs import check_size_px

    check_size_px(name, value)
    return None if value is None else float(value)


def analyze_photo(path, *, diameter_px=None, length_px=None, rotation_deg=None, look="auto", min_score=None):
    """Find the rods in one photo and measure the pile.

    Parameters
    ----------
    path : str or Path
        A PNG, JPEG or TIFF photo of a backlit pile.
    diameter_px, length_px : float, optional
        Rod diameter and length in pixels; each one not given is calibrated from the photo.
    rotation_deg : float, optional
        Camera rotation (the pile appears turned counter-clockwise by it); overrides the one
        the walls and floor show (0 when they are not in the photo).
    look : {"auto", "line", "body", "silhouette"}
        What a rod looks like: learned from the photo, or forced (see
        :func:`rodvision.detection.detect_rods`).
    min_score : float, optional
        Rods scoring below this (0..1) are dropped (default 0.3, see
        :func:`rodvision.detection.detect_rods`).

    Returns
    -------
    PhotoAnalysis

    Raises
    ------
    InputError
        The file is not a readable photo, a size is not a positive number, the rotation is not
        a number of degrees within 45, or no rods are found; the message names the file or the
        parameter.
    """
    from rodvision.detection.imageio import load_photo
    from rodvision.detection.pile_region import check_rotation_deg, find_cell, find_pile_region

    diameter_px = _checked_size_px(diameter_px, "diameter_px")
    length_px = _checked_size_px(length_px, "length_px")
    check_rotation_deg(rotation_deg)
    photo = load_photo(path, dtype=np.float32)  # the cell, the detector and the overlay work in float32
    with _errors_naming(photo.path):
        cell = find_cell(photo.image, rotation_deg=rotation_deg)
        interior = cell.interior_mask()  # for the detector and the pile region
        detection = _detect_in_cell(photo.image, cell, interior, diameter_px, length_px, look, min_score)
        if len(detection.rods) == 0:
            raise InputError(f"{photo.path}: no rods found in the photo")
        region = find_pile_region(photo.image, detection.diameter_px, cell, interior)
        rods = _with_pile_columns(detection.rods, region.frame)
        measures = _measure(rods, region.box_width_d)
    return PhotoAnalysis(
        path=photo.path,
        image=photo.image,
        photo_info=photo.to_dict(),
        rods=rods,
        region=region,
        diameter_px=float(detection.diameter_px),
        length_px=float(detection.length_px),
        diameter_source="auto" if diameter_px is None else "given",
        length_source="auto" if length_px is None else "given",
        calibration=dict(detection.calibration),
        measures=measures,
    )


@contextmanager
def _errors_naming(path):
    """Make every :class:`InputError` raised inside name the photo (the stages call it "image")."""
    try:
        yield
    except InputError as exc:
        message = str(exc)
        if str(path) in message:
            raise
        raise InputError(f"{path}: {message.removeprefix('image: ')}") from None


def detect_in_photo(image, *, diameter_px=None, length_px=None, rotation_deg=None):
    """The detection step of :func:`analyze_photo`: find the cell, then the rods inside it.

    ``rotation_deg``, if given, overrides the camera rotation that the cell's edges show.

    The detector sees the photo with the outside of the cell mirrored in from the inside
    (:func:`rodvision.detection.pile_region.mirror_outside_cell`), so that the edges of the wall and floor
    bands are not taken for bright lines, and looks only inside the cell.

    Returns
    -------
    (rodvision.detection.pile_region.Cell, rodvision.detection.detect.Detection)
    """
    from rodvision.detection.pile_region import find_cell

    cell = find_cell(image, rotation_deg=rotation_deg)
    return cell, _detect_in_cell(image, cell, cell.interior_mask(), diameter_px, length_px)


def _detect_in_cell(image, cell, interior, diameter_px, length_px, look="auto", min_score=None):
    """:func:`detect_in_photo` in a cell already found (``interior`` its interior mask)."""
    from rodvision.detection import detect_rods
    from rodvision.detection.pile_region import mirror_outside_cell

    mirrored = mirror_outside_cell(image, cell)
    return detect_rods(mirrored, diameter_px=diameter_px, length_px=length_px, mask=interior, look=look,
                       min_score=min_score)


def _with_pile_columns(detected, frame):
    """The detected rods with pile columns added, contract columns first.

    ``angle_deg`` becomes the angle in the pile (the camera rotation taken out, as the measures
    need it); the angle as seen on the photo is kept as ``angle_seen_deg``.
    """
    rods = frame.add_pile_columns(detected.assign(angle_seen_deg=detected["angle_deg"]))
    first = list(PILE_COLUMNS) + list(PIXEL_COLUMNS) + ["angle_seen_deg"]
    return rods[first + [name for name in rods.columns if name not in first]].reset_index(drop=True)


def _measure(rods, box_width_d):
    """The pile measures of a rod table in its box: the scalars and voids that analyze writes
    (no curves: measure the rod table with :func:`rodvision.measures.measure_pile` for them)."""
    from rodvision.measures import measure_pile

    return measure_pile(rods, box_width_d=box_width_d, with_curves=False)


def _plain(value):
    """A summary value as a plain float, int, bool or str (NaN stays NaN)."""
    if isinstance(value, np.generic):
        return value.item()
    return value


def summary_row(analysis):
    """One summary row (a flat dict) for a photo: calibration, cell, rod count and measures.

    The cell's columns (:meth:`rodvision.detection.pile_region.PileRegion.to_dict`) include
    ``rotation_deg``, ``rotation_found`` (false when no wall or floor showed it, then it is 0 or
    the one given), ``rotation_source``, which edges were found, and ``x_from``, ``y_from``,
    ``box_width_from`` (the walls and floor, or the photo's edges: a window of the pile).
    """
    cell = analysis.region.cell
    info = analysis.photo_info
    row = {
        "file": str(analysis.path),
        "status": "ok",
        "error": "",
        "n_rods": len(analysis.rods),
        "diameter_px": analysis.diameter_px,
        "diameter_source": analysis.diameter_source,
        "length_px": analysis.length_px,
        "length_source": analysis.length_source,
        "px_per_d": analysis.region.frame.px_per_d,
        "aspect_ratio": analysis.length_px / analysis.diameter_px,
        **analysis.region.to_dict(),
        "image_width_px": cell.shape_px[1],
        "image_height_px": cell.shape_px[0],
        "bit_depth": info["bit_depth"],
        "color_conversion": info["color_conversion"],
        "mean_score": float(analysis.rods["score"].mean()) if "score" in analysis.rods else float("nan"),
    }
    for name in ("diameter", "length"):
        row[f"{name}_spread_px"] = _plain(analysis.calibration.get(name, {}).get("spread_px", float("nan")))
    for key, value in analysis.calibration.get("look", {}).items():  # the look learned (rodvision.detection.look)
        row[f"look_{key}"] = float("nan") if value is None else _plain(value)
    for key, value in analysis.measures.scalars.items():
        if np.isscalar(value):
            row.setdefault(key, _plain(value))
    return row


def output_paths(out_dir, photo_path):
    """The per-photo output files: dict ``rods``, ``overlay``, ``voids`` -> Path."""
    stem = Path(photo_path).stem
    return {name: Path(out_dir) / f"{stem}{suffix}" for name, suffix in zip(("rods", "overlay", "voids"), OUTPUT_SUFFIXES)}


def write_photo_outputs(analysis, out_dir):
    """Write ``P.rods.csv``, ``P.voids.csv`` and ``P.overlay.png``.

    Everything is computed before the first file is written, and each file is written
    atomically.
    """
    from rodvision.detection.overlay import draw_overlay, write_overlay

    paths = output_paths(out_dir, analysis.path)
    as_seen = analysis.rods.assign(angle_deg=analysis.rods["angle_seen_deg"])
    canvas = draw_overlay(analysis.image, as_seen, analysis.region.cell)
    write_rod_table(analysis.rods, paths["rods"])
    with atomic_output(paths["voids"]) as tmp:
        analysis.measures.voids.to_csv(tmp, index=False, float_format="%.10g")
    write_overlay(paths["overlay"], canvas)
    return paths


def _analyze_and_write(path, out_dir, diameter_px, length_px, rotation_deg=None, look="auto", min_score=None):
    """The batch task for one photo: analyse, write its files, return its summary row.

    On any failure the photo's output files (stale ones included) are removed before the error
    goes on, so the folder never holds results that this run did not produce.
    """
    try:
        analysis = analyze_photo(path, diameter_px=diameter_px, length_px=length_px, rotation_deg=rotation_deg,
                                 look=look, min_score=min_score)
        write_photo_outputs(analysis, out_dir)
        return summary_row(analysis)
    except BaseException:
        for stale in output_paths(out_dir, path).values():
            stale.unlink(missing_ok=True)
        raise


def expand_photo_paths(paths):
    """Expand folders into the photos they hold (sorted); keep files as given, in order.

    Raises
    ------
    InputError
        No paths are given, or two photos would write the same output files.
    """
    expanded = []
    for path in map(Path, paths):
        if path.is_dir():
            expanded.extend(sorted(p for p in path.iterdir() if p.suffix.lower() in PHOTO_SUFFIXES))
        else:
            expanded.append(path)
    if not expanded:
        raise InputError("photos: no photo files given")
    first_with_stem = {}
    for path in expanded:
        other = first_with_stem.setdefault(path.stem, path)
        if other != path:
            raise InputError(f"photos: {other} and {path} would write the same output files {path.stem}.*")
    return expanded


@dataclass
class BatchSummary:
    """The outcome of :func:`analyze_batch`.

    Attributes
    ----------
    rows : list of dict
        One summary row per photo, in the order given (failed photos have ``status`` "failed"
        and their reason in ``error``).
    failures : list of dict
        ``file`` and ``error`` (one line) of each photo that failed.
    """

    rows: list
    failures: list

    @property
    def n_failed(self):
        """Number of photos that failed."""
        return len(self.failures)


def _json_ready(value):
    """NaN and infinities become None: JSON has no such numbers."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def analyze_batch(paths, out_dir, *, diameter_px=None, length_px=None, rotation_deg=None, look="auto", min_score=None,
                  jobs=1, scheduler=None, progress=True, on_failure=None):
    """Analyse many photos and write their files and the batch summary.

    Parameters
    ----------
    paths : iterable of str or Path
        Photo files, or folders of photos.
    out_dir : str or Path
        Output folder (created if needed).
    diameter_px, length_px : float, optional
        Override the calibration for every photo.
    rotation_deg : float, optional
        Override the camera rotation for every photo.
    look, min_score
        As for :func:`analyze_photo`, for every photo.
    jobs : int
        Worker processes (1: serial, in this process).
    scheduler : str, optional
        Address of an existing Dask scheduler (or set ``DASK_SCHEDULER_ADDRESS``).
    progress : bool
        Show a progress bar across the batch.
    on_failure : callable, optional
        Called with the one-line reason of each failure as it happens.

    Returns
    -------
    BatchSummary

    Raises
    ------
    InputError
        No photos, clashing output names, an output folder that is a file, a bad size or
        rotation, or a bad ``jobs`` / scheduler.
    """
    from rodsim.tasks import failure_reason, map_tasks
    from rodvision.detection.pile_region import check_rotation_deg

    paths = expand_photo_paths(paths)
    diameter_px = _checked_size_px(diameter_px, "diameter_px")
    length_px = _checked_size_px(length_px, "length_px")
    check_rotation_deg(rotation_deg)
    rotation_deg = None if rotation_deg is None else float(rotation_deg)
    out_dir = ensure_output_folder(out_dir)
    task = functools.partial(_analyze_and_write, out_dir=out_dir, diameter_px=diameter_px, length_px=length_px,
                             rotation_deg=rotation_deg, look=look, min_score=min_score)
    rows_by_path, failures_by_path = {}, {}
    for path, row, error in map_tasks(task, paths, jobs=jobs, scheduler=scheduler, desc="photos", progress=progress):
        if error is None:
            rows_by_path[path] = row
            continue
        reason = failure_reason(path, error)
        failures_by_path[path] = {"file": str(path), "error": reason}
        rows_by_path[path] = {"file": str(path), "status": "failed", "error": reason}
        if on_failure is not None:
            on_failure(reason)
    summary = BatchSummary(
        rows=[rows_by_path[path] for path in paths],
        failures=[failures_by_path[path] for path in paths if path in failures_by_path],
    )
    settings = {"diameter_px": diameter_px, "length_px": length_px, "rotation_deg": rotation_deg, "look": look,
                "min_score": min_score, "jobs": jobs,
                "scheduler": scheduler}
    _write_summary(out_dir, summary, settings)
    return summary


def _write_summary(out_dir, summary, settings):
    """Write ``summary.csv`` (one row per photo) and ``summary.json`` (rows, failures, settings)."""
    from rodsim import __version__

    table = pd.DataFrame(summary.rows)
    with atomic_output(out_dir / "summary.csv") as tmp:
        table.to_csv(tmp, index=False, float_format="%.10g")
    write_json(
        out_dir / "summary.json",
        {
            "version": __version__,
            "settings": settings,
            "n_photos": len(summary.rows),
            "n_failed": summary.n_failed,
            "photos": [{key: _json_ready(_plain(value)) for key, value in row.items()} for row in summary.rows],
            "failures": summary.failures,
        },
    )
