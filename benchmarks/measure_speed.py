"""Speed of the pile measures, each against a simple baseline run in the same process.

Targets (issue 5): all measures of a 2000-rod table in 1 s or less; voids of a 2.6 Mpx photo in
0.2 s or less. The table is the sample alpha 12 pile made by the simulator
(``sample_images/alpha12_clean.truth.csv``, 2000 rods); the photo is that pile rendered at the
scale that makes it 2.6 Mpx. Baselines: an O(n^2) loop over rods for Q~(r), every pair through
the same exact gap kernel for contacts, and a raster flood fill (scipy.ndimage opening and
labelling) for the voids of the photo and of the table (drawn at 10 px per D). Times are the best of ``--repeat`` runs.

    /work/venv/bin/python benchmarks/measure_speed.py
"""

import argparse
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
from scipy import ndimage

from rodsim.geometry import rod_gaps, shape_code
from rodsim.render import render_photo
from rodvision.measures import contacts, measure_pile, orientational_correlation, voids_from_image, voids_from_table
from rodvision.measures.rods import rod_arrays, rod_polygons
from rodvision.measures.voids import background_mask, cell_mask, opening_radius_px
from timing import best_time

SAMPLE = Path(__file__).resolve().parent.parent / "sample_images" / "alpha12_clean.truth.csv"
BOX_WIDTH_D = 336.0
PHOTO_PX = 2.6e6


def correlation_by_rod_loop(table, r_max_L=3.0, dr_L=0.05):
    """Baseline Q~(r): for each rod, distances to all later rods, binned (O(n^2))."""
    x, y = table["x"].to_numpy(), table["y"].to_numpy()
    theta = np.deg2rad(table["angle_deg"].to_numpy())
    length = table["length"].mean()
    n_bins = int(round(r_max_L / dr_L))
    sums, counts = np.zeros(n_bins), np.zeros(n_bins)
    for i in range(len(x) - 1):
        r_L = np.hypot(x[i + 1 :] - x[i], y[i + 1 :] - y[i]) / length
        near = r_L <= r_max_L
        index = np.minimum((r_L[near] / dr_L).astype(int), n_bins - 1)
        counts += np.bincount(index, minlength=n_bins)
        sums += np.bincount(index, weights=np.cos(2 * (theta[i + 1 :][near] - theta[i])), minlength=n_bins)
    return sums / np.maximum(counts, 1)


def contacts_all_pairs(table, gap_tol_d):
    """Baseline contacts: the exact gap of every one of the n (n - 1) / 2 pairs."""
    i, j = np.triu_indices(len(table), k=1)
    pairs = np.ascontiguousarray(np.column_stack([i, j]), dtype=np.int64)
    gaps = rod_gaps(*(table[name].to_numpy(float) for name in ("x", "y")), np.deg2rad(table["angle_deg"].to_numpy(float)),
                    table["length"].to_numpy(float), table["diameter"].to_numpy(float), shape_code("rectangle"), pairs)
    return int(np.count_nonzero(gaps <= gap_tol_d))


def voids_by_flood_fill(image, mask, radius_px):
    """Baseline photo voids: binary opening with a disc, flood-fill labelling, open labels dropped."""
    background = background_mask(image, mask) | ~mask
    offsets = np.arange(-int(np.ceil(radius_px)), int(np.ceil(radius_px)) + 1)
    disc = np.hypot(*np.meshgrid(offsets, offsets)) <= radius_px
    opened = ndimage.binary_opening(background, structure=disc)
    labels, n_labels = ndimage.label(opened)
    open_labels = np.unique(np.concatenate([labels[~mask], labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    areas = np.bincount(labels.ravel(), minlength=n_labels + 1)
    areas[open_labels] = 0
    return int(np.count_nonzero(areas))


def voids_of_raster(table, px_per_d, gap_tol_d):
    """Baseline table voids: draw the rods into a raster at ``px_per_d``, then flood-fill it."""
    polygons = rod_polygons(rod_arrays(table))
    height_px = int((table["y"].max() + table["length"].max()) * px_per_d) + 1
    width_px = int(BOX_WIDTH_D * px_per_d) + 1
    image = np.full((height_px, width_px), 255, dtype=np.uint8)
    corners = [np.round(np.asarray(p.exterior.coords)[:4] * px_per_d * [1, -1] + [0, height_px - 1]).astype(np.int32)
               for p in polygons]
    cv2.fillPoly(image, corners, 0)
    return voids_by_flood_fill(image, np.ones(image.shape, bool), 0.5 * gap_tol_d * px_per_d)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=3, help="runs of each timing (best is kept)")
    args = parser.parse_args()

    table = pd.read_csv(SAMPLE)[["x", "y", "angle_deg", "length", "diameter"]]
    measure_pile(table.head(200), n_bootstrap=2)  # compile the numba kernels once
    print(f"table: {len(table)} rods (alpha 12, box {BOX_WIDTH_D:g} D)")

    t_all, measures = best_time(lambda: measure_pile(table, box_width_d=BOX_WIDTH_D), args.repeat)
    print(f"all measures (measure_pile, bootstrap 200):  {t_all:.3f} s   target <= 1 s   "
          f"[{measures.scalars['void_count']} voids, {len(contacts(table, 0.05))} contacts]")
    t_fast, _ = best_time(lambda: measure_pile(table, box_width_d=BOX_WIDTH_D, n_bootstrap=0), args.repeat)
    print(f"all measures without the bootstrap:          {t_fast:.3f} s")

    t_q, _ = best_time(lambda: orientational_correlation(table), args.repeat)
    t_q_base, _ = best_time(lambda: correlation_by_rod_loop(table), 1)
    print(f"Q~(r), r <= 3 L: cell lists (numba) {t_q:.4f} s  vs  O(n^2) rod loop {t_q_base:.4f} s   ratio {t_q_base / t_q:.1f}x")

    t_c, found = best_time(lambda: len(contacts(table, 0.05)), args.repeat)
    t_c_base, found_base = best_time(lambda: contacts_all_pairs(table, 0.05), 1)
    print(f"contacts:        cKDTree candidates {t_c:.4f} s  vs  all n^2/2 pairs  {t_c_base:.4f} s   ratio {t_c_base / t_c:.1f}x"
          f"   (same count: {found == found_base})")

    t_t, table_voids = best_time(lambda: voids_from_table(table, 0.4), args.repeat)
    t_t_base, n_raster = best_time(lambda: voids_of_raster(table, 10.0, 0.4), 1)
    print(f"table voids:     exact polygons {t_t:.4f} s  vs  raster at 10 px/D + flood fill {t_t_base:.4f} s   "
          f"ratio {t_t_base / t_t:.1f}x   [{len(table_voids)} vs {n_raster} voids]")

    px_per_d = np.sqrt(PHOTO_PX / ((BOX_WIDTH_D + 4.0) * (table["y"].max() + 12.0)))
    photo = render_photo(table, px_per_d=px_per_d, box_width_d=BOX_WIDTH_D)
    mask = cell_mask(photo.image.shape, photo.frame, BOX_WIDTH_D)
    radius_px = opening_radius_px(px_per_d, 0.2)
    print(f"photo: {photo.image.shape[1]} x {photo.image.shape[0]} = {photo.image.size / 1e6:.2f} Mpx at {px_per_d:.2f} px/D, "
          f"opening radius {radius_px:.2f} px")
    t_v, voids = best_time(lambda: voids_from_image(photo.image, mask, px_per_d, 0.2, 12.0, frame=photo.frame), args.repeat)
    t_v_base, n_base = best_time(lambda: voids_by_flood_fill(photo.image, mask, radius_px), 1)
    print(f"photo voids:     distance transforms {t_v:.4f} s  vs  ndimage opening + flood fill {t_v_base:.4f} s   "
          f"ratio {t_v_base / t_v:.1f}x   target <= 0.2 s   [{len(voids)} vs {n_base} voids]")


if __name__ == "__main__":
    main()
