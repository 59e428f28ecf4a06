"""Accuracy of rod detection on rendered photos: rodvision against OpenCV's line segment detector.

Photos of piles at several aspect ratios are rendered at 3, 5, 8 and 12 pixels per D under three
imaging conditions (``rodsim.render.CONDITIONS``: clean; typical = noise 3 %, blur 0.3 D, 30 %
illumination gradient, JPEG 85; hard = noise 4 %, blur 0.3 D, 50 % gradient, JPEG 75, weak
bright line). On the same photos, inside the same cell mask, this script runs

- rodvision: the detector as ``rodvision analyze`` runs it (diameter and length calibrated from
  each photo, or with ``--given-size`` the true ones),
- the baseline: ``cv2.createLineSegmentDetector().detect``, each segment taken as a rod,

matches each to the truth one to one (:func:`rodvision.detection.matching.match_rods`: centre within
0.75 D across and 0.25 L along the truth rod, angle within 5 degrees, Hungarian assignment) and
prints per condition and scale, pooled over the photos: precision, recall, F1, angle RMSE
(degrees), centre RMSE (D), median absolute relative length error, and the error of
Q = <cos 2 theta> (pooled, and the worst photo), with the targets of issue 4.

Run::

    /work/venv/bin/python benchmarks/detect_accuracy.py          # small piles, a few minutes
    /work/venv/bin/python benchmarks/detect_accuracy.py --full   # the whole grid

Piles are poured and settled by ``rodsim.pile.build_pile`` in a box 4 rod lengths wide.
"""

import argparse
import time

import numpy as np
import pandas as pd

from rodsim.errors import InputError
from rodsim.pile import build_pile
from rodsim.render import CONDITIONS, render_photo
from rodsim.rodtable import normalize_angle_deg
from rodvision.analyze import detect_in_photo
from rodvision.detection.matching import detection_scores
from rodvision.detection.pile_region import find_cell

SCALES_PX_PER_D = (3, 5, 8, 12)
DEFAULT = {"alphas": (8, 20), "seeds": (1,), "rods_per_pile": 80}
FULL = {"alphas": (8, 12, 20, 30, 40), "seeds": (1, 2, 3), "rods_per_pile": 250}
BOX_WIDTH_L = 4.0  # box width in rod lengths

TARGETS = "targets: F1 >= 0.995 clean (>= 5 px/D; angle RMSE <= 0.3 deg, centre RMSE <= 0.1 D, length error <= 2 %), " \
    ">= 0.97 typical, >= 0.95 hard, >= 0.9 at 3 px/D; |Q error| <= 0.01 everywhere"


def lsd_rods(image_u8, mask, diameter_px):
    """The baseline: OpenCV's line segment detector, each segment centred inside the mask as a rod."""
    import cv2

    return segment_rods(cv2.createLineSegmentDetector().detect(image_u8)[0], mask, diameter_px)


def segment_rods(lines, mask, diameter_px):
    """Line segments (N x 1 x 4 array of x0, y0, x1, y1, or None) as a rod table, those centred inside the mask."""
    if lines is None:
        return pd.DataFrame(columns=["x_px", "y_px", "angle_deg", "length_px", "diameter_px"])
    x0, y0, x1, y1 = lines.reshape(-1, 4).T.astype(float)
    rods = pd.DataFrame(
        {
            "x_px": 0.5 * (x0 + x1),
            "y_px": 0.5 * (y0 + y1),
            "angle_deg": normalize_angle_deg(np.rad2deg(np.arctan2(-(y1 - y0), x1 - x0))),
            "length_px": np.hypot(x1 - x0, y1 - y0),
            "diameter_px": float(diameter_px),
        }
    )
    rows = np.clip(np.round(rods["y_px"]).astype(int), 0, mask.shape[0] - 1)
    cols = np.clip(np.round(rods["x_px"]).astype(int), 0, mask.shape[1] - 1)
    return rods[mask[rows, cols]].reset_index(drop=True)


def _pooled(pairs):
    """Scores pooled over photos: their tables side by side, far apart, in one matching."""
    shift_px = 1e7
    detected = pd.concat([det.assign(x_px=det["x_px"] + k * shift_px) for k, (det, _) in enumerate(pairs)])
    truth = pd.concat([tru.assign(x_px=tru["x_px"] + k * shift_px) for k, (_, tru) in enumerate(pairs)])
    pooled = detection_scores(detected.reset_index(drop=True), truth.reset_index(drop=True))
    per_photo = [abs(detection_scores(det, tru)["q_error"]) for det, tru in pairs]
    pooled["worst_q_error"] = float(np.max(per_photo))  # NaN when a photo gave no detections
    return pooled


COLUMNS = ["condition", "px_per_d", "method", "n_truth", "n_detected", "precision", "recall", "f1", "angle_rmse_deg",
           "centre_rmse_d", "median_abs_length_error", "q_error", "worst_q_error", "time_s"]


def score_condition(piles, condition, scale, given_size=False):
    """Render every pile at one condition and scale, detect with both methods, return their two pooled rows."""
    pairs = {"rodvision": [], "LSD": []}
    seconds = {"rodvision": 0.0, "LSD": 0.0}
    for (alpha, seed), pile in piles.items():
        photo = render_photo(pile.table, scale, box_width_d=pile.meta["box_width"], **CONDITIONS[condition], seed=seed)
        image = photo.image.astype(np.float64) / np.iinfo(photo.image.dtype).max
        sizes = {"diameter_px": scale, "length_px": scale * alpha} if given_size else {}
        started = time.perf_counter()
        try:
            cell, detection = detect_in_photo(image, **sizes)
            found = detection.rods
        except InputError:  # e.g. calibration saw no rods: every rod is missed
            cell, found = find_cell(image), photo.truth.iloc[:0]
        seconds["rodvision"] += time.perf_counter() - started
        started = time.perf_counter()
        baseline = lsd_rods(photo.image, cell.interior_mask(), scale)
        seconds["LSD"] += time.perf_counter() - started
        pairs["rodvision"].append((found, photo.truth))
        pairs["LSD"].append((baseline, photo.truth))
    return [{"condition": condition, "px_per_d": scale, "method": method, **_pooled(pairs[method]), "time_s": seconds[method]}
            for method in ("rodvision", "LSD")]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--full", action="store_true", help="the whole grid (alpha 8 to 40, three seeds, bigger piles)")
    parser.add_argument("--conditions", nargs="+", default=list(CONDITIONS), choices=list(CONDITIONS))
    parser.add_argument("--scales", nargs="+", type=float, default=list(SCALES_PX_PER_D), metavar="PX_PER_D")
    parser.add_argument("--given-size", action="store_true",
                        help="give rodvision the true rod diameter and length instead of calibrating them")
    args = parser.parse_args(argv)
    grid = FULL if args.full else DEFAULT
    started = time.perf_counter()
    piles = {(alpha, seed): build_pile(alpha, seed, width_d=BOX_WIDTH_L * alpha, n_rods=grid["rods_per_pile"])
             for alpha in grid["alphas"] for seed in grid["seeds"]}
    print(f"piles: rodsim.pile.build_pile; alpha {list(grid['alphas'])}, seeds {list(grid['seeds'])}, "
          f"{grid['rods_per_pile']} rods each, box {BOX_WIDTH_L:g} L wide; rod size "
          f"{'given' if args.given_size else 'calibrated from each photo'}")
    print(TARGETS)
    print(" ".join(f"{name:>10.10}" for name in COLUMNS), flush=True)
    rows = []
    for condition in args.conditions:
        for scale in args.scales:
            for row in score_condition(piles, condition, scale, args.given_size):
                rows.append(row)
                print(" ".join(f"{row[name]:>10.4f}" if isinstance(row[name], float) else f"{row[name]:>10}" for name in COLUMNS),
                      flush=True)
    table = pd.DataFrame(rows)
    ours = table[table["method"] == "rodvision"]
    lsd = table[table["method"] == "LSD"]
    print(f"mean F1: rodvision {ours['f1'].mean():.3f}, LSD {lsd['f1'].mean():.3f}; "
          f"detection time rodvision / LSD = {ours['time_s'].sum() / lsd['time_s'].sum():.2f}; "
          f"wall time {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
