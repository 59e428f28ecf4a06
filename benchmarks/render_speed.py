"""Speed and edge accuracy of rodsim.render against cv2 drawing of the same rods, side by side.

The target photo is the paper's: 2000 rods of aspect ratio 12 in a cell 28 rod lengths wide, at
8 pixels per D (about 2.6 Mpx); the target is 2 s or less on one core. The baseline draws the same
rod rectangles with ``cv2.fillPoly`` (anti-aliased, 4 bits of sub-pixel precision): no lens line,
no pixel integration, so it shows what the physics and the exact coverage cost. Accuracy: the
darkness of each of 196 isolated black rods, summed over its pixels, against its area from shapely.

Run: ``/work/venv/bin/python benchmarks/render_speed.py`` (add ``--repeat N`` for more timings).
"""

import argparse

import numpy as np
import pandas as pd
import shapely

from timing import best_time

ALPHA = 12.0
N_RODS = 2000
WIDTH_D = 28 * ALPHA
HEIGHT_D = 100.0
PX_PER_D = 8.0
SUBPIXEL_BITS = 4


def random_rods(seed=0):
    """Rods at random in a cell of the paper's size (overlap allowed: rendering does not care)."""
    rng = np.random.default_rng(seed)
    half = ALPHA / 2
    return pd.DataFrame({
        "x": rng.uniform(half, WIDTH_D - half, N_RODS), "y": rng.uniform(half, HEIGHT_D, N_RODS),
        "angle_deg": rng.uniform(-89.999, 90.0, N_RODS), "length": ALPHA, "diameter": 1.0,
    })


def isolated_rods(seed=1, n_side=14):
    """Rods one per grid cell (pitch alpha + 2 D), random angles and sub-pixel offsets: no contacts."""
    rng = np.random.default_rng(seed)
    pitch = ALPHA + 2.0
    x, y = (grid.ravel() for grid in np.meshgrid((np.arange(n_side) + 0.5) * pitch, (np.arange(n_side) + 0.5) * pitch))
    return pd.DataFrame({
        "x": x + rng.uniform(-0.5, 0.5, x.size), "y": y + rng.uniform(-0.5, 0.5, x.size),
        "angle_deg": rng.uniform(-89.999, 90.0, x.size), "length": ALPHA, "diameter": 1.0,
    }), n_side * pitch


def corners_px(truth):
    """The four corners of each rod rectangle in pixel coordinates, shape (n, 4, 2)."""
    theta = np.deg2rad(truth["angle_deg"].to_numpy())
    axis = np.stack([np.cos(theta), -np.sin(theta)], axis=1) * (truth["length_px"].to_numpy() / 2)[:, None]
    across = np.stack([np.sin(theta), np.cos(theta)], axis=1) * (truth["diameter_px"].to_numpy() / 2)[:, None]
    centre = truth[["x_px", "y_px"]].to_numpy()
    return np.stack([centre - axis - across, centre + axis - across, centre + axis + across, centre - axis + across], axis=1)


def draw_with_cv2(truth, shape_px):
    """Baseline: anti-aliased cv2 polygons of the rods (darkness 1 inside), as float in [0, 1]."""
    import cv2

    canvas = np.zeros(shape_px, dtype=np.uint8)
    scale = 2**SUBPIXEL_BITS
    for quad in corners_px(truth):
        cv2.fillPoly(canvas, [np.round(quad * scale).astype(np.int32)], 255, lineType=cv2.LINE_AA, shift=SUBPIXEL_BITS)
    return canvas / 255.0


def area_errors(darkness, truth):
    """Relative error of each rod's summed darkness against its area from shapely."""
    errors = []
    for polygon in shapely.polygons(corners_px(truth)):
        x0, y0, x1, y1 = (int(v) for v in np.round(polygon.bounds))
        errors.append(darkness[y0 - 2 : y1 + 3, x0 - 2 : x1 + 3].sum() / polygon.area - 1.0)
    return np.abs(np.array(errors))


def main():
    from rodsim import optics
    from rodsim.render import render_photo

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeat", type=int, default=3, help="timings per method; the best is reported")
    args = parser.parse_args()

    table = random_rods()
    render_photo(table.head(5), PX_PER_D, box_width_d=WIDTH_D)  # compile (or load) the numba kernels
    render_seconds, photo = best_time(lambda: render_photo(table, PX_PER_D, box_width_d=WIDTH_D), args.repeat)
    cv2_seconds, _ = best_time(lambda: draw_with_cv2(photo.truth, photo.image.shape), args.repeat)
    rows, cols = photo.image.shape
    print(f"photo: {N_RODS} rods, alpha {ALPHA:g}, {PX_PER_D:g} px/D, {cols} x {rows} = {rows * cols / 1e6:.2f} Mpx")
    print(f"rodsim.render.render_photo : {render_seconds:6.3f} s   (target <= 2 s)")
    print(f"cv2.fillPoly LINE_AA       : {cv2_seconds:6.3f} s")
    print(f"ratio render / cv2         : {render_seconds / cv2_seconds:6.1f}")

    sparse, box_d = isolated_rods()
    black = render_photo(sparse, PX_PER_D, box_width_d=box_d, rim_contrast=1.0, line_contrast=0.0, bit_depth=16)
    darkness = 1.0 - black.image / (optics.BACKGROUND_LEVEL * 65535)
    drawn = draw_with_cv2(black.truth, black.image.shape)
    for name, image in (("render_photo (black rods)", darkness), ("cv2.fillPoly LINE_AA", drawn)):
        errors = area_errors(image, black.truth)
        print(f"rod area error, {name:26s}: median {np.median(errors):.2e}, max {errors.max():.2e} ({errors.size} rods)")


if __name__ == "__main__":
    main()
