"""Photos of opaque rods (silhouettes, no axial line) drawn with plain numpy and cv2, with truth.

No rodsim optics: each rod is a rectangle filled at ``SUPERSAMPLE`` times the resolution and
averaged down (anti-aliased), the background lit with a linear gradient, then a Gaussian blur,
Poisson and read noise. Rod tables are in pixels (``x_px``, ``y_px``, ``angle_deg`` counter-
clockwise as seen, y down, ``length_px``, ``diameter_px``).
"""

import cv2
import numpy as np
import pandas as pd
import shapely

#: Drawing resolution, times the photo's (anti-aliasing of the rods' edges).
SUPERSAMPLE = 8
COLUMNS = ["x_px", "y_px", "angle_deg", "length_px", "diameter_px"]


def rod_polygon(x_px, y_px, angle_deg, length_px, diameter_px):
    """Corners (4 x 2, pixels) of a rod's rectangle."""
    a = np.deg2rad(angle_deg)
    u = np.array([np.cos(a), -np.sin(a)])  # along the rod, y down
    n = np.array([np.sin(a), np.cos(a)])
    c = np.array([x_px, y_px])
    hl, hd = 0.5 * length_px, 0.5 * diameter_px
    return np.array([c - hl * u - hd * n, c + hl * u - hd * n, c + hl * u + hd * n, c - hl * u + hd * n])


def rods_table(rows):
    return pd.DataFrame(rows, columns=COLUMNS).astype(float)


def draw(rods, shape, *, body=0.15, background=0.6, blur_d=0.0, photon_noise=0.01, read_noise=0.005,
         gradient=0.0, gradient_angle_deg=30.0, seed=0):
    """A photo (float32, full scale 1) of ``rods`` as opaque silhouettes.

    ``body`` is the rods' brightness as a fraction of the background's, ``blur_d`` the Gaussian
    blur's sigma in rod diameters, ``gradient`` the fall of the light across the photo.
    """
    height, width = shape
    s = SUPERSAMPLE
    canvas = np.zeros((height * s, width * s), np.uint8)
    for rod in rods.itertuples():
        # fillPoly fills the sub-pixels on the outline too: the outline is half a sub-pixel in.
        corners = rod_polygon(rod.x_px, rod.y_px, rod.angle_deg, rod.length_px - 1.0 / s, rod.diameter_px - 1.0 / s)
        # Pixel centres sit at integer coordinates: the supersampled grid is offset by (s - 1) / 2.
        cv2.fillPoly(canvas, [np.round((corners * s + 0.5 * (s - 1)) * 16).astype(np.int32)], 255,
                     lineType=cv2.LINE_8, shift=4)
    cover = cv2.resize(canvas.astype(np.float32) / 255.0, (width, height), interpolation=cv2.INTER_AREA)
    transmission = 1.0 - (1.0 - body) * cover
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
    g = np.deg2rad(gradient_angle_deg)
    along = (xx - width / 2) * np.cos(g) - (yy - height / 2) * np.sin(g)
    light = background * (1.0 - gradient * (along / max(np.abs(along).max(), 1.0) + 1.0) / 2.0)
    image = light * transmission
    diameter_px = float(np.median(rods["diameter_px"])) if len(rods) else 5.0
    if blur_d > 0:
        image = cv2.GaussianBlur(image, (0, 0), blur_d * diameter_px)
    rng = np.random.default_rng(seed)
    image = image + photon_noise * np.sqrt(np.maximum(image, 0) * background) * rng.standard_normal(shape)
    image = image + read_noise * background * rng.standard_normal(shape)
    return np.clip(image, 0, 1).astype(np.float32)


def _polygon(row):
    return shapely.Polygon(rod_polygon(row["x_px"], row["y_px"], row["angle_deg"], row["length_px"],
                                       row["diameter_px"]))


def place(groups, shape, rng, margin_px=2.0, attempts=400):
    """Place groups of rods (each a table about the origin) at random positions and rotations,
    none overlapping another group (shapely, with ``margin_px`` of clearance) nor the border."""
    height, width = shape
    frame = shapely.box(margin_px, margin_px, width - 1 - margin_px, height - 1 - margin_px)
    placed, taken = [], []
    for group in groups:
        for _ in range(attempts):
            turn = rng.uniform(-90, 90)
            x0, y0 = rng.uniform(0, width), rng.uniform(0, height)
            moved = _turned(group, turn, x0, y0)
            hull = shapely.union_all([_polygon(r) for _, r in moved.iterrows()])
            if frame.contains(hull) and not any(hull.distance(t) < margin_px for t in taken):
                placed.append(moved)
                taken.append(hull)
                break
    return pd.concat(placed, ignore_index=True) if placed else rods_table([])


def _turned(group, turn_deg, x0, y0):
    a = np.deg2rad(turn_deg)
    x, y = group["x_px"].to_numpy(), group["y_px"].to_numpy()
    # Counter-clockwise as seen with y down.
    out = group.copy()
    out["x_px"] = x0 + x * np.cos(a) + y * np.sin(a)
    out["y_px"] = y0 - x * np.sin(a) + y * np.cos(a)
    out["angle_deg"] = (group["angle_deg"] + turn_deg + 90.0) % 180.0 - 90.0
    return out


def bundle(k, diameter_px, length_px, stagger_px=0.0, rng=None):
    """``k`` touching parallel horizontal rods about the origin; each shifted along by up to
    ``stagger_px`` (uniform, random) when ``rng`` is given."""
    shifts = rng.uniform(-stagger_px, stagger_px, k) if rng is not None and stagger_px else np.zeros(k)
    y = (np.arange(k) - 0.5 * (k - 1)) * diameter_px
    return rods_table([(s, yy, 0.0, length_px, diameter_px) for s, yy in zip(shifts, y)])


def crossing(diameter_px, length_px, angle_deg):
    """Two rods crossing at their middles at ``angle_deg``."""
    return rods_table([(0.0, 0.0, 0.0, length_px, diameter_px), (0.0, 0.0, angle_deg, length_px, diameter_px)])


def scene(seed, diameter_px, alpha, shape=(360, 360), n_groups=14, max_bundle=1, stagger_d=0.0,
          n_crossings=0):
    """Random groups (singles, bundles of up to ``max_bundle`` rods, crossings) placed apart."""
    rng = np.random.default_rng(seed)
    length_px = alpha * diameter_px
    groups = [crossing(diameter_px, length_px, rng.uniform(30, 90)) for _ in range(n_crossings)]
    for _ in range(n_groups - n_crossings):
        k = int(rng.integers(1, max_bundle + 1))
        groups.append(bundle(k, diameter_px, length_px, stagger_d * diameter_px, rng))
    return place(groups, shape, rng)
