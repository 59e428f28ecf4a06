"""Accuracy of the silhouette detector (rodvision.detection.silhouette) on opaque rods.

Two families of photos, seeds no test uses:

- drawn with numpy/cv2 (tests/silhouettes.py): groups of ``k`` touching parallel rods (flush or
  staggered by up to 1.5 D), two crossings, alpha 5 to 40 (above k), blur sigma 0 to 0.35 D, gradient up to
  0.5, background 0.2 to 0.9, body 0.05 to 0.3 of it;
- rodsim.render with line_contrast=0 (no bright line) of piles from rodsim.pile.build_pile.

Prints, per family, scale (px/D) and bundle size (or alpha): F1 with the size given, and the
calibrated D and L errors (estimate_silhouette_size_px) against the truth.

    python benchmarks/silhouette_accuracy.py [--quick]
"""

import argparse
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))

import silhouettes  # noqa: E402

from rodsim.errors import InputError  # noqa: E402
from rodsim.pile import build_pile  # noqa: E402
from rodsim.render import render_photo  # noqa: E402
from rodvision.detection.matching import detection_scores  # noqa: E402
from rodvision.detection.silhouette import estimate_silhouette_size_px, find_silhouette_rods  # noqa: E402

SEED_BASE = 7000
SCALES_PX = (3.0, 5.0, 8.0)
BUNDLES = (1, 2, 3, 5, 10)
ALPHAS = (5.0, 10.0, 20.0, 40.0)
PILE_ALPHAS = (5.0, 10.0, 30.0)


def drawn_photo(seed, diameter_px, k):
    """A drawn photo of groups of ``k`` touching rods and two crossings, with its truth."""
    rng = np.random.default_rng(seed)
    # A bundle at least as wide as long reads as well across as along: alpha > k.
    alphas = [a for a in ALPHAS if a > k]
    alpha = alphas[seed % len(alphas)]
    length_px = alpha * diameter_px
    side = int(max(360, 2.2 * length_px, 3.5 * k * diameter_px))
    groups = [silhouettes.crossing(diameter_px, length_px, rng.uniform(30, 90)) for _ in range(2)]
    groups += [silhouettes.bundle(k, diameter_px, length_px, 1.5 * diameter_px * (i % 2), rng) for i in range(8)]
    truth = silhouettes.place(groups, (side, side), rng)
    image = silhouettes.draw(truth, (side, side), body=rng.uniform(0.05, 0.3), background=rng.uniform(0.2, 0.9),
                             blur_d=rng.uniform(0.0, 0.35), photon_noise=rng.uniform(0.0, 0.03),
                             gradient=rng.uniform(0.0, 0.5), gradient_angle_deg=rng.uniform(0, 360), seed=seed)
    return image, truth, None, alpha


def pile_photo(seed, diameter_px, alpha):
    """A rodsim.render photo (no bright line) of a small rodsim pile, with its truth and cell mask."""
    rng = np.random.default_rng(seed)
    pile = build_pile(alpha, seed=seed, n_rods=int(3000 / alpha + 60))
    photo = render_photo(pile.table, diameter_px, line_contrast=0.0, blur_d=rng.uniform(0.0, 0.8),
                         photon_noise=rng.uniform(0.0, 0.03), gradient=rng.uniform(0.0, 0.5), seed=seed)
    height, width = photo.image.shape
    rows, cols = np.mgrid[0:height, 0:width]
    x, y = photo.frame.pixel_to_pile_xy(cols.ravel(), rows.ravel())
    cell = photo.meta["cell_d"]
    mask = ((x > cell["x_left"]) & (x < cell["x_right"]) & (y > cell["y_floor"])).reshape(height, width)
    return photo.image, photo.truth, mask, alpha


def measure(image, truth, mask, alpha, diameter_px):
    found = find_silhouette_rods(image, diameter_px, alpha * diameter_px, mask)
    f1 = detection_scores(found, truth)["f1"]
    try:
        d_px, l_px, _ = estimate_silhouette_size_px(image, mask)
        return f1, d_px / diameter_px - 1.0, l_px / (alpha * diameter_px) - 1.0
    except InputError:
        return f1, np.nan, np.nan


def report(name, rows):
    rows = np.array(rows)
    f1, d_err, l_err = rows.T
    print(f"{name:28s} n={len(rows):2d}  F1 mean {np.mean(f1):.3f} min {np.min(f1):.3f}   "
          f"|D err| mean {np.nanmean(np.abs(d_err)) * 100:5.1f} % max {np.nanmax(np.abs(d_err)) * 100:5.1f} %   "
          f"|L err| mean {np.nanmean(np.abs(l_err)) * 100:5.1f} % max {np.nanmax(np.abs(l_err)) * 100:5.1f} %   "
          f"failed {int(np.isnan(d_err).sum())}", flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two photos per cell instead of four")
    args = parser.parse_args()
    n = 2 if args.quick else 4
    for diameter_px in SCALES_PX:
        for k in BUNDLES:
            rows = [measure(*drawn_photo(SEED_BASE + 100 * k + i, diameter_px, k), diameter_px) for i in range(n)]
            report(f"drawn {diameter_px:g} px/D, bundles of {k}", rows)
    for diameter_px in SCALES_PX:
        for alpha in PILE_ALPHAS:
            rows = [measure(*pile_photo(SEED_BASE + 10 * i + int(alpha), diameter_px, alpha), diameter_px)
                    for i in range(max(1, n // 2))]
            report(f"rodsim pile {diameter_px:g} px/D, alpha {alpha:g}", rows)


if __name__ == "__main__":
    main()
