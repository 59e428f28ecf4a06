"""Robustness of rod detection over a randomised family of looks (issue 15): rodvision against LSD.

Each photo is a pile rendered by :func:`rodsim.looks.render_look_photo` in a look drawn by
:func:`rodsim.looks.draw_look` (transparent rods with a bright line, dark bodies, opaque
silhouettes, front-lit rods; any background, blur, noise, JPEG, gradient, dust, scratches,
camera rotation, walls in the frame, partly or not at all). Photo ``k`` has look seed
``LOOK_SEED_START[split] + k`` (no test uses these seeds), look class ``LOOK_CLASSES[k % 4]``
and scale ``SCALES_PX_PER_D[(k // 4) % 3]``, so every class meets every scale equally often; its
pile cycles (shifted by one each round of 12 photos) through the piles of every generator in :data:`GENERATORS` (alpha 5 to 60, a few
hundred rods each, box ``max(4 L, 40 D)`` wide) that imports.

On each photo it runs

- rodvision as ``rodvision analyze`` does (:func:`rodvision.analyze.detect_in_photo`: the cell
  found by :func:`rodvision.detection.pile_region.find_cell`, rod size calibrated from the photo,
  or with ``--size-given`` the true D and L passed as ``--diameter-px --length-px`` are),
- OpenCV's LSD (``cv2.createLineSegmentDetector``, each segment a rod, in the same cell), and FLD
  (``cv2.ximgproc.createFastLineDetector``) if opencv-contrib is installed,

matches each to the truth one to one (:func:`rodvision.detection.matching.detection_scores`) and prints per
look class and scale: the mean and 5th-percentile F1, the median |D error| and |L error| of the
calibration and the fraction of photos within 3 %, angle and centre RMSE over the matched rods,
mean and worst |error of Q|, the median |rotation found - true| where walls show, the fraction of
photos without walls that report a rotation, the walls and floor reported per photo where none
shows (false) and not reported where one shows (missed), and the mean F1 of LSD (and FLD). With
``--csv`` it writes one row per photo. A photo on which the detector raises counts as all rods
missed; the reason is printed and counted under ``failed``.

At :data:`MEASURE_MIN_PX_PER_D` and above it also compares the pile measures
(:func:`rodvision.measures.measure_pile`) of the detected table with those of the truth: the bulk
packing fraction phi, the mean contact number <c> and the void exponent beta, printed as the mean
and worst |d phi|, |d <c>|, |d beta| per look class and scale (phi and <c> where the truth has at
least :data:`MIN_BULK_RODS` rods in its bulk window, beta where both tables give a fit). Both
tables are put in pile coordinates through the cell that the cell finder found, as ``rodvision
analyze`` does (the detected rods at the calibrated diameter, the true rods at the true one; a
photo with no walls found is a window of the pile: x = (x_px + 0.5) / D, y = (rows - 0.5 - y_px)
/ D, box the photo's width), and both are measured at the same gap tolerance
(:func:`rodvision.measures.default_gap_tol_d` of the truth: the larger of 2 px and 0.05 D), so
the differences are those of the rod table alone.

The last line puts the issue's targets beside the measured values.

Two disjoint ranges of look seeds: ``--split tune`` (from 10000) and ``--split report`` (from
20000, the default). Tune the detector's constants on ``tune`` only, and quote figures from
``report``; the piles are the same in both.

Run::

    /work/venv/bin/python benchmarks/detect_robustness.py                 # 216 photos, report seeds
    /work/venv/bin/python benchmarks/detect_robustness.py --quick         # 24 photos of smaller piles
    /work/venv/bin/python benchmarks/detect_robustness.py --split tune --photos 48 --csv robustness.csv
    /work/venv/bin/python benchmarks/detect_robustness.py --split tune --size-given   # detection alone, true D and L
"""

import argparse
import importlib
import time

import numpy as np
import pandas as pd
from detect_accuracy import lsd_rods, segment_rods

from rodsim.errors import InputError
from rodsim.looks import LOOK_CLASSES, draw_look, render_look_photo
from rodvision.analyze import detect_in_photo
from rodvision.detection.matching import detection_scores
from rodvision.detection.pile_region import find_cell
from rodvision.measures import default_gap_tol_d, measure_pile

LOOK_SEED_START = {"tune": 10_000, "report": 20_000}
"""Look seed of photo 0 of each split; tests keep below 10000."""
SPLIT_SIZE = 10_000
"""Photos a split may hold, so that the splits' look seeds never meet."""
SCALES_PX_PER_D = (3, 5, 8)
GENERATORS = {
    # name: (module, function); each is called as function(alpha, seed, n_rods=..., width_d=...)
    "monte_carlo": ("rodsim.pile", "build_pile"),
    "rigid": ("rodsim.rigid", "build_rigid_pile"),
}
DEFAULT = {"photos": 216, "alphas": (5, 8, 12, 20, 30, 40, 60), "seeds": (1, 2), "rods_per_pile": 200}
QUICK = {"photos": 24, "alphas": (5, 12, 30, 60), "seeds": (1,), "rods_per_pile": 100}
BOX_WIDTH_L, MIN_BOX_WIDTH_D = 4.0, 40.0
PHOTOS_PER_ROUND = len(LOOK_CLASSES) * len(SCALES_PX_PER_D)
"""Photos in which every class meets every scale once; the pile of photo k is (k + k // this) mod n."""
WITHIN = 0.03
"""Calibrated D and L count as right within this relative error (the issue's target)."""
ROTATION_REPORTED_DEG = 0.05
"""A photo without walls 'reports a rotation' when the cell finder gives more than this."""
MEASURE_MIN_PX_PER_D = 5
"""The pile measures are compared at this scale and above (the issue's target)."""
MEASURE_BOOTSTRAP = 0
"""Bootstrap draws of the void fit: beta itself needs none, and they cost most of the measuring."""
MEASURES = {"phi": "packing_fraction", "c": "contact_number", "beta": "void_exponent"}
"""Short name: key of :attr:`rodvision.measures.PileMeasures.scalars`, of the measures compared."""
BULK_MEASURES = ("phi", "c")
"""The measures taken in the bulk window (beta is of every void of the table)."""
MIN_BULK_RODS = 10
"""phi and <c> are compared only where the truth has this many rods in the bulk window (fewer: a few rods' noise)."""

TARGETS = ("targets (issue 15): F1 mean >= 0.98 and 5th percentile >= 0.95 at >= 5 px/D, mean >= 0.90 at 3 px/D; "
           "D and L within 3 % on 95 % of photos at >= 5 px/D; |Q error| <= 0.01; angle RMSE <= 0.5 deg; "
           "at >= 5 px/D per look class |d phi| <= 0.01, |d <c>| <= 0.1, |d beta| <= 0.1; "
           "no wall-less photo reports a rotation; rotation within 0.2 deg where walls show")


def available_generators():
    """The pile generators of :data:`GENERATORS` that import: {name: function}."""
    found = {}
    for name, (module, function) in GENERATORS.items():
        try:
            found[name] = getattr(importlib.import_module(module), function)
        except (ImportError, AttributeError) as error:
            print(f"generator {name}: not available ({module}.{function}: {error})")
    return found


def build_piles(generators, grid):
    """Every generator's piles: a list of (generator name, alpha, seed, rod table, box width in D)."""
    piles = []
    for name, build in generators.items():
        for alpha in grid["alphas"]:
            for seed in grid["seeds"]:
                width_d = max(BOX_WIDTH_L * alpha, MIN_BOX_WIDTH_D)
                pile = build(alpha, seed, n_rods=grid["rods_per_pile"], width_d=width_d)
                table = getattr(pile, "table", pile)
                box_width_d = getattr(pile, "meta", {}).get("box_width", width_d)
                piles.append((name, alpha, seed, table, box_width_d))
    return piles


def fld_detector():
    """OpenCV's fast line detector, or None when cv2.ximgproc (opencv-contrib) is not installed."""
    import cv2

    ximgproc = getattr(cv2, "ximgproc", None)
    return ximgproc.createFastLineDetector() if ximgproc is not None else None


def _as_8bit(image):
    return image if image.dtype == np.uint8 else (image // 257).astype(np.uint8)


def pile_measures(table, frame, box_width_d, gap_tol_d):
    """phi, <c> and beta (:data:`MEASURES`) of a table with pixel columns, put in the pile by ``frame``;
    NaN where they cannot be measured (no rods, too few for a bulk window or a void fit)."""
    try:
        scalars = measure_pile(frame.add_pile_columns(table), box_width_d=box_width_d, gap_tol_d=gap_tol_d,
                               n_bootstrap=MEASURE_BOOTSTRAP, with_curves=False).scalars
    except InputError:
        return {**dict.fromkeys(MEASURES, np.nan), "n_bulk": 0}
    return {**{name: float(scalars[key]) for name, key in MEASURES.items()}, "n_bulk": int(scalars["n_rods_bulk"])}


def measure_differences(found, truth, cell, diameter_px, px_per_d):
    """The pile measures of the detected and the true table through the cell found, and their differences.

    The detected rods are put in the pile at the calibrated diameter, the true ones at the true
    scale; both at the truth's gap tolerance. Returns a dict: ``phi``, ``c``, ``beta`` of the
    truth (``true_`` prefix), of the detection (``found_``) and detection minus truth (``d_``; for
    phi and <c> NaN when the truth has fewer than :data:`MIN_BULK_RODS` rods in its bulk window),
    and the truth's rods in its bulk window (``n_bulk_true``).
    """
    true_frame = cell.frame(px_per_d)
    gap_tol_d = default_gap_tol_d(true_frame.add_pile_columns(truth))
    true = pile_measures(truth, true_frame, cell.width_px / px_per_d, gap_tol_d)
    if len(found) and np.isfinite(diameter_px):
        seen = pile_measures(found, cell.frame(diameter_px), cell.width_px / diameter_px, gap_tol_d)
    else:
        seen = dict.fromkeys(MEASURES, np.nan)
    row = {"gap_tol_d": gap_tol_d, "n_bulk_true": true["n_bulk"]}
    for name in MEASURES:
        comparable = true["n_bulk"] >= MIN_BULK_RODS or name not in BULK_MEASURES
        row.update({f"true_{name}": true[name], f"found_{name}": seen[name],
                    f"d_{name}": seen[name] - true[name] if comparable else np.nan})
    return row


def measure_photo(k, pile, fld, look_seed_start, size_given=False):
    """Render photo ``k`` of a pile, detect with rodvision, LSD and FLD; return its row of figures.

    With ``size_given`` the true D and L (px) are passed to the detection, as ``rodvision analyze
    --diameter-px --length-px`` does, so that the F1 is that of the detection alone."""
    generator, alpha, pile_seed, table, box_width_d = pile
    look_class = LOOK_CLASSES[k % len(LOOK_CLASSES)]
    scale = SCALES_PX_PER_D[(k // len(LOOK_CLASSES)) % len(SCALES_PX_PER_D)]
    look = draw_look(look_seed_start + k, look_class)
    photo = render_look_photo(table, scale, look, box_width_d=box_width_d)
    truth = photo.truth
    image = photo.image.astype(np.float64) / np.iinfo(photo.image.dtype).max
    walls = photo.meta["walls_in_frame"]
    row = {"photo": k, "generator": generator, "alpha": alpha, "pile_seed": pile_seed, "look_seed": look["seed"],
           "look_class": look_class, "framing": look["framing"], "px_per_d": scale, "n_truth": len(truth),
           "height_px": image.shape[0], "width_px": image.shape[1], "walls_shown": any(walls.values()),
           "rotation_true_deg": look["rotation_deg"], "error": ""}
    started = time.process_time()
    try:
        size_px = {"diameter_px": float(scale), "length_px": float(scale * alpha)} if size_given else {}
        cell, detection = detect_in_photo(image, **size_px)
        found, diameter_px, length_px = detection.rods, detection.diameter_px, detection.length_px
    except Exception as error:  # noqa: BLE001 (InputError: e.g. no rods seen; anything else is a bug to report)
        cell, found, diameter_px, length_px = find_cell(image), truth.iloc[:0], np.nan, np.nan
        row["error"] = str(error) if isinstance(error, InputError) else f"{type(error).__name__}: {error}"
    row["cpu_s"] = time.process_time() - started
    scores = detection_scores(found, truth)
    row.update({name: scores[name] for name in ("n_detected", "n_matched", "precision", "recall", "f1",
                                                 "angle_rmse_deg", "centre_rmse_d", "q_error")})
    row.update(d_error=diameter_px / scale - 1.0, l_error=length_px / (scale * alpha) - 1.0,
               rotation_found_deg=cell.rotation_deg,
               false_walls=sum(cell.found[name] and not shown for name, shown in walls.items()),
               missed_walls=sum(shown and not cell.found[name] for name, shown in walls.items()))
    mask, grey = cell.interior_mask(), _as_8bit(photo.image)
    row["lsd_f1"] = detection_scores(lsd_rods(grey, mask, scale), truth)["f1"]
    row["fld_f1"] = detection_scores(segment_rods(fld.detect(grey), mask, scale), truth)["f1"] if fld else np.nan
    if scale >= MEASURE_MIN_PX_PER_D:
        row.update(measure_differences(found, truth, cell, diameter_px, scale))
    return row


def _pooled_rms(rmse, weights):
    """RMS over every matched rod of several photos, from each photo's RMS and its number of matches."""
    keep = weights > 0
    return float(np.sqrt(np.sum(weights[keep] * rmse[keep] ** 2) / np.sum(weights[keep]))) if keep.any() else np.nan


def summarise(rows):
    """One line of figures per look class and scale (and 'all' per scale), from the per-photo rows."""
    lines = []
    for (look_class, scale), group in _groups(rows):
        walled, open_ = group[group["walls_shown"]], group[~group["walls_shown"]]
        lines.append({
            "class": look_class, "px/D": scale, "photos": len(group),
            "F1 mean": group["f1"].fillna(0).mean(), "F1 p5": group["f1"].fillna(0).quantile(0.05),
            "|dD| med": group["d_error"].abs().median(), "D<=3%": (group["d_error"].abs() <= WITHIN).mean(),
            "|dL| med": group["l_error"].abs().median(), "L<=3%": (group["l_error"].abs() <= WITHIN).mean(),
            "ang rmse": _pooled_rms(group["angle_rmse_deg"].to_numpy(), group["n_matched"].to_numpy()),
            "ctr rmse": _pooled_rms(group["centre_rmse_d"].to_numpy(), group["n_matched"].to_numpy()),
            "|dQ| mean": group["q_error"].abs().mean(), "|dQ| max": group["q_error"].abs().max(),
            "|drot| wall": (walled["rotation_found_deg"] - walled["rotation_true_deg"]).abs().median(),
            "rot no wall": (open_["rotation_found_deg"].abs() > ROTATION_REPORTED_DEG).mean() if len(open_) else np.nan,
            "false walls": group["false_walls"].mean(), "missed walls": group["missed_walls"].mean(),
            **_measure_errors(group),
            "LSD F1": group["lsd_f1"].fillna(0).mean(), "FLD F1": group["fld_f1"].mean(),
            "failed": int((group["error"] != "").sum()),
        })
    return pd.DataFrame(lines)


def _measure_errors(group):
    """Mean and worst |d phi|, |d <c>|, |d beta| of a group of photos (NaN below the measuring scale)."""
    out = {}
    for name in MEASURES:
        errors = group[f"d_{name}"].abs() if f"d_{name}" in group else pd.Series(dtype=float)
        out.update({f"|d{name}| mean": errors.mean(), f"|d{name}| max": errors.max()})
    return out


def _worst_per_class(rows, column):
    """'class value' pairs: the largest |column| of each look class's photos."""
    return ", ".join(f"{look_class} {rows.loc[rows['look_class'] == look_class, column].abs().max():.3f}"
                     for look_class in LOOK_CLASSES if (rows["look_class"] == look_class).any())


def targets_line(rows, summary):
    """The issue's targets beside the figures measured, on one line."""
    fine = rows[rows["px_per_d"] >= MEASURE_MIN_PX_PER_D]
    coarse = rows[rows["px_per_d"] < MEASURE_MIN_PX_PER_D]
    f1_fine = fine["f1"].fillna(0)
    sized = ((fine["d_error"].abs() <= WITHIN) & (fine["l_error"].abs() <= WITHIN)).mean()
    walled, open_ = rows[rows["walls_shown"]], rows[~rows["walls_shown"]]
    reporting = int((open_["rotation_found_deg"].abs() > ROTATION_REPORTED_DEG).sum())
    parts = [
        f"F1 mean at >= {MEASURE_MIN_PX_PER_D} px/D {f1_fine.mean():.3f} (>= 0.98), p5 {f1_fine.quantile(0.05):.3f} (>= 0.95)",
        f"F1 mean at 3 px/D {coarse['f1'].fillna(0).mean():.3f} (>= 0.90)",
        f"D and L within 3 % at >= {MEASURE_MIN_PX_PER_D} px/D {sized:.2f} of photos (>= 0.95)",
        f"max |dQ| per class: {_worst_per_class(rows, 'q_error')} (<= 0.01)",
        f"max angle RMSE (pooled per class and scale) {summary['ang rmse'].max():.3f} deg (<= 0.5)",
    ]
    for name, target in (("phi", 0.01), ("c", 0.1), ("beta", 0.1)):
        if f"d_{name}" in fine:
            measured = int(fine[f"d_{name}"].notna().sum())
            truth_only = fine[f"true_{name}"].notna() & fine[f"found_{name}"].isna()
            if name in BULK_MEASURES:
                truth_only &= fine["n_bulk_true"] >= MIN_BULK_RODS
            parts.append(f"max |d {name}| per class at >= {MEASURE_MIN_PX_PER_D} px/D: {_worst_per_class(fine, f'd_{name}')} "
                         f"(<= {target:g}; compared on {measured} of {len(fine)} photos, "
                         f"not measurable on the detection alone on {int(truth_only.sum())})")
    parts.append(f"wall-less photos reporting a rotation {reporting} of {len(open_)} (0)")
    rotation_error = (walled["rotation_found_deg"] - walled["rotation_true_deg"]).abs().max()
    parts.append(f"max |rotation error| where walls show {rotation_error:.3f} deg (<= 0.2)")
    return "measured against targets: " + "; ".join(parts)


def _groups(rows):
    for scale in sorted(rows["px_per_d"].unique()):
        at_scale = rows[rows["px_per_d"] == scale]
        for look_class in LOOK_CLASSES:
            group = at_scale[at_scale["look_class"] == look_class]
            if len(group):
                yield (look_class, scale), group
        yield ("all", scale), at_scale


def _measure_text(row):
    """The measure differences of a photo's row, for its progress line ('' below the measuring scale)."""
    return "".join(f" d{name} {row['d_' + name]:+.3f}" for name in MEASURES if "d_" + name in row)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="24 photos of smaller piles (a few minutes)")
    parser.add_argument("--photos", type=int, default=None, metavar="N", help="number of photos (default 216; quick 24)")
    parser.add_argument("--csv", default=None, metavar="PATH", help="write one row per photo to this CSV")
    parser.add_argument("--split", choices=tuple(LOOK_SEED_START), default="report",
                        help="look seeds: tune (10000 up; tune constants here only) or report (20000 up; quote these)")
    parser.add_argument("--size-given", action="store_true",
                        help="pass the true D and L to the detection (as analyze --diameter-px --length-px): detection alone")
    args = parser.parse_args(argv)
    grid = dict(QUICK if args.quick else DEFAULT)
    if args.photos is not None:
        if not 1 <= args.photos <= SPLIT_SIZE:
            parser.error(f"--photos: must be 1 to {SPLIT_SIZE} (a split's look seeds)")
        grid["photos"] = args.photos
    started = time.perf_counter()
    generators = available_generators()
    piles = build_piles(generators, grid)
    fld = fld_detector()
    print(f"piles: {', '.join(generators)}; alpha {list(grid['alphas'])}, seeds {list(grid['seeds'])}, "
          f"{grid['rods_per_pile']} rods each, box max({BOX_WIDTH_L:g} L, {MIN_BOX_WIDTH_D:g} D) wide "
          f"({time.perf_counter() - started:.0f} s)")
    look_seed_start = LOOK_SEED_START[args.split]
    print(f"photos: {grid['photos']}, split {args.split}: look seeds {look_seed_start} to "
          f"{look_seed_start + grid['photos'] - 1}, scales {list(SCALES_PX_PER_D)} px/D; "
          f"{'rod size GIVEN (true D and L)' if args.size_given else 'rod size calibrated from each photo'}; pile measures compared at >= {MEASURE_MIN_PX_PER_D} px/D")
    if fld is None:
        print("FLD: not available (cv2.ximgproc needs opencv-contrib, which is not installed)")
    rows = []
    for k in range(grid["photos"]):
        rows.append(measure_photo(k, piles[(k + k // PHOTOS_PER_ROUND) % len(piles)], fld, look_seed_start,
                                  args.size_given))
        row = rows[-1]
        print(f"  photo {k:3d} {row['look_class']:>10} {row['framing']:>7} {row['px_per_d']} px/D alpha {row['alpha']:>3} "
              f"{row['width_px']}x{row['height_px']} F1 {row['f1']:.3f} LSD {row['lsd_f1']:.3f} "
              f"dD {row['d_error']:+.3f} rot {row['rotation_found_deg']:+.2f}/{row['rotation_true_deg']:+.2f}"
              f"{_measure_text(row)}"
              f"{' ' + row['error'] if row['error'] else ''}", flush=True)
    table = pd.DataFrame(rows)
    if args.csv:
        table.to_csv(args.csv, index=False)
        print(f"wrote {args.csv}")
    print(TARGETS)
    print(f"rod size: {'GIVEN (true D and L passed to the detection)' if args.size_given else 'calibrated from each photo'}")
    summary = summarise(table)
    with pd.option_context("display.width", 300, "display.max_columns", 40, "display.float_format", "{:.3f}".format):
        print(summary.to_string(index=False))
    print(targets_line(table, summary))
    print(f"wall time {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
