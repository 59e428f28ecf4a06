"""Accuracy of ``rodvision analyze`` on the bundled sample photos, against OpenCV's LSD.

For each ``sample_images/NAME.png`` (or the photos given) with its ``NAME.truth.csv``, runs the
analysis as ``rodvision analyze`` does (rod size calibrated from the photo, camera rotation
taken out) and the baseline of ``detect_accuracy.py`` (``cv2.createLineSegmentDetector``, each
segment a rod, inside the same cell), matches both to the truth one to one
(:func:`rodvision.detection.matching.match_rods`) and prints per photo: the calibrated D and L in pixels
beside the true ones, precision, recall, F1, angle RMSE (degrees, as seen in the photo), centre
RMSE (D), median absolute length error and the error of Q = <cos 2 theta>.

    /work/venv/bin/python benchmarks/sample_accuracy.py              # the four bundled samples (~30 s)
    /work/venv/bin/python benchmarks/sample_accuracy.py photo.png    # any photo with photo.truth.csv beside it
"""

import argparse
from pathlib import Path

import cv2
import pandas as pd

from detect_accuracy import lsd_rods
from rodvision.analyze import analyze_photo
from rodvision.detection.matching import detection_scores

SAMPLES = Path(__file__).resolve().parent.parent / "sample_images"
FIGURES = ("precision", "recall", "f1", "angle_rmse_deg", "centre_rmse_d", "median_abs_length_error", "q_error")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("photos", nargs="*", type=Path, help="photos with NAME.truth.csv beside them (default: the samples)")
    args = parser.parse_args(argv)
    photos = args.photos or sorted(SAMPLES.glob("*.png"))
    print(f"{'photo':<28} {'method':>9} {'D px':>11} {'L px':>13} " + " ".join(f"{name[:9]:>9}" for name in FIGURES))
    for photo in photos:
        truth = pd.read_csv(photo.with_name(photo.stem + ".truth.csv"))
        analysis = analyze_photo(photo)
        ours = analysis.rods.assign(angle_deg=analysis.rods["angle_seen_deg"])  # truth angles are as seen
        true_d, true_l = truth["diameter_px"].median(), truth["length_px"].median()
        grey = cv2.imread(str(photo), cv2.IMREAD_GRAYSCALE)
        baseline = lsd_rods(grey, analysis.region.cell.interior_mask(), true_d)
        for method, found, sizes in (("rodvision", ours, (analysis.diameter_px, analysis.length_px)),
                                     ("LSD", baseline, (float("nan"), float("nan")))):
            scores = detection_scores(found, truth)
            print(f"{photo.name:<28} {method:>9} {sizes[0]:>5.2f}/{true_d:<5.2f} {sizes[1]:>6.1f}/{true_l:<6.1f} "
                  + " ".join(f"{scores[name]:>9.4f}" for name in FIGURES), flush=True)


if __name__ == "__main__":
    main()
