"""Hand-built rod tables with known answers, shared by the measure tests (and checked here)."""

from pathlib import Path

import numpy as np
import pandas as pd
import shapely
from scipy.spatial import cKDTree

from rodsim.geometry import rod_gaps, shape_code
from rodvision.measures.rods import rod_arrays, rod_polygons


SAMPLE_PILE = Path(__file__).resolve().parent.parent / "sample_images" / "alpha12_clean.truth.csv"
"""A settled alpha 12 pile of 2000 rods made by the simulator (the truth table of a sample photo)."""


def sample_corner():
    """The lower-left corner (x < 100 D, y < 80 D; 315 rods) of :data:`SAMPLE_PILE`."""
    pile = pd.read_csv(SAMPLE_PILE)[["x", "y", "angle_deg", "length", "diameter"]]
    return pile[(pile["x"] < 100) & (pile["y"] < 80)].reset_index(drop=True)


def rod_table(x, y, angle_deg, length, diameter=1.0):
    """A rod table from columns (scalars broadcast)."""
    x, y, angle_deg, length, diameter = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(v, dtype=float)) for v in (x, y, angle_deg, length, diameter))
    )
    return pd.DataFrame({"x": x, "y": y, "angle_deg": angle_deg, "length": length, "diameter": diameter})


def brick(n_rows=12, n_per_row=8, length=12.0, row_gap_d=0.02, tip_gap_d=0.01):
    """Horizontal rods laid like bricks: rows ``1 + row_gap_d`` apart, even rows of ``n_per_row``
    rods and odd rows of ``n_per_row - 1`` shifted by half a period, tips ``tip_gap_d`` apart.

    Returns
    -------
    (pandas.DataFrame, float, int)
        The table, the box width (D) and the exact number of pairs closer than any tolerance
        between ``max(row_gap_d, tip_gap_d)`` and the diagonal gaps.
    """
    period = length + tip_gap_d
    xs, ys = [], []
    for row in range(n_rows):
        count = n_per_row if row % 2 == 0 else n_per_row - 1
        x0 = 0.5 * length + (0.5 * period if row % 2 else 0.0)
        xs.append(x0 + period * np.arange(count))
        ys.append(np.full(count, 0.5 + row * (1.0 + row_gap_d)))
    table = rod_table(np.concatenate(xs), np.concatenate(ys), 0.0, length)
    n_even, n_odd = (n_rows + 1) // 2, n_rows // 2
    in_row = n_even * (n_per_row - 1) + n_odd * (n_per_row - 2)
    between_rows = (n_rows - 1) * 2 * (n_per_row - 1)
    return table, n_per_row * period - tip_gap_d, in_row + between_rows


def cage(centre_x=30.0, centre_y=20.0, half_width=6.0, half_height=4.0, junction_gap_d=0.0, tilt_deg=0.0):
    """Four unit-diameter rods enclosing one rectangular void 2 half_width x 2 half_height (D^2).

    The horizontal rods are 2 half_width + 2 long; the vertical ones stand between them,
    ``junction_gap_d`` short of touching at each end. The whole cage is turned by ``tilt_deg``.
    """
    local_x = np.array([0.0, 0.0, -half_width - 0.5, half_width + 0.5])
    local_y = np.array([-half_height - 0.5, half_height + 0.5, 0.0, 0.0])
    turn = np.deg2rad(tilt_deg)
    x = centre_x + local_x * np.cos(turn) - local_y * np.sin(turn)
    y = centre_y + local_x * np.sin(turn) + local_y * np.cos(turn)
    angles = (np.array([0.0, 0.0, 90.0, 90.0]) + tilt_deg + 90.0) % 180.0 - 90.0
    angles[angles == -90.0] = 90.0
    lengths = [2 * half_width + 2, 2 * half_width + 2, 2 * half_height - 2 * junction_gap_d, 2 * half_height - 2 * junction_gap_d]
    return rod_table(x, y, angles, lengths)


def disc_lattice(n_columns=6, n_rows=6, spacing_d=1.0, hexagonal=False):
    """Unit discs (spherocylinders with L = D) on a lattice resting on the floor at x, y >= 0.5.

    Square: centres ``spacing_d`` apart in rows and columns. Hexagonal: rows
    ``spacing_d * sqrt(3) / 2`` apart, every other one shifted by half a spacing. At
    ``spacing_d = 1`` every disc touches its 4 (square) or 6 (hexagonal) neighbours.
    """
    column, row = np.meshgrid(np.arange(n_columns), np.arange(n_rows))
    shift = 0.5 * (row % 2) if hexagonal else 0.0
    x = 0.5 + spacing_d * (column + shift)
    y = 0.5 + spacing_d * row * (np.sqrt(3.0) / 2.0 if hexagonal else 1.0)
    return rod_table(x.ravel(), y.ravel(), 0.0, 1.0)


def opened_square_void_area(gap_tol_d, radius=0.5):
    """The area of the void between four touching discs at the corners of a square of side
    2 ``radius``, opened by a disc of radius g = ``gap_tol_d`` / 2.

    The square less the discs, less a cusp at each of the 4 points of contact: the part of the
    triangle (two touching centres, the centre of the g-disc touching both) that none of the
    three discs covers.
    """
    g = 0.5 * gap_tol_d
    grown = radius + g
    beta = np.arccos(radius / grown)  # at a disc's centre, between the contact and the g-disc
    cusp = radius * np.sqrt(grown**2 - radius**2) - radius**2 * beta - 0.5 * g**2 * (np.pi - 2.0 * beta)
    return (2.0 * radius) ** 2 - np.pi * radius**2 - 4.0 * cusp


def ideal_gas(n=3000, length=12.0, width=400.0, height=400.0, seed=0):
    """Rods with independent uniform centres and angles (overlaps allowed): an isotropic pile."""
    rng = np.random.default_rng(seed)
    return rod_table(rng.uniform(0, width, n), rng.uniform(0, height, n), rng.uniform(-90, 90, n), length)


def random_sequential(n=400, length=12.0, width=120.0, height=120.0, seed=0, shape="rectangle", batch=400):
    """Non-overlapping rods with random centres and angles added one batch at a time (RSA)."""
    rng = np.random.default_rng(seed)
    code = shape_code(shape)
    accepted = np.empty((0, 3))
    reach = np.hypot(length, 1.0)
    for _ in range(200):
        if len(accepted) >= n:
            break
        new = np.column_stack([rng.uniform(0, width, batch), rng.uniform(0, height, batch), rng.uniform(-np.pi / 2, np.pi / 2, batch)])
        both = np.vstack([accepted, new])
        pairs = cKDTree(both[:, :2]).query_pairs(reach, output_type="ndarray")
        pairs = pairs[pairs[:, 1] >= len(accepted)]
        ones = np.ones(len(both))
        gaps = rod_gaps(both[:, 0], both[:, 1], both[:, 2], length * ones, ones, code, np.ascontiguousarray(pairs, dtype=np.int64))
        rejected = np.unique(pairs[gaps <= 0.0, 1])
        keep = np.setdiff1d(np.arange(len(accepted), len(both)), rejected)
        accepted = np.vstack([accepted, both[keep]])
    accepted = accepted[:n]
    return rod_table(accepted[:, 0], accepted[:, 1], np.rad2deg(accepted[:, 2]), length)


def shapely_gaps(table, shape="rectangle"):
    """All pairwise rod gaps by shapely (an independent reference), as an (n, n) array.

    Rectangles: the distance between the polygons. Spherocylinders: the distance between the
    axis segments less one diameter (exact, unlike a polygonised outline).
    """
    rods = rod_arrays(table)
    if shape == "rectangle":
        outlines = rod_polygons(rods, shape)
        return shapely.distance(outlines[:, None], outlines[None, :])
    half = 0.5 * (rods.length - rods.diameter)
    dx, dy = half * np.cos(rods.theta_rad), half * np.sin(rods.theta_rad)
    axes = shapely.linestrings(np.stack([np.column_stack([rods.x - dx, rods.y - dy]), np.column_stack([rods.x + dx, rods.y + dy])], axis=1))
    reach = 0.5 * (rods.diameter[:, None] + rods.diameter[None, :])
    return np.clip(shapely.distance(axes[:, None], axes[None, :]) - reach, 0.0, None)


def test_cases_do_not_overlap():
    for table in (brick()[0], cage(), random_sequential(n=150, seed=3)):
        gaps = shapely_gaps(table)
        np.fill_diagonal(gaps, np.inf)
        assert gaps.min() >= 0.0
        polygons = rod_polygons(rod_arrays(table))
        assert np.isclose(shapely.union_all(polygons).area, np.sum(shapely.area(polygons)), rtol=1e-12)


def test_brick_contact_formula_matches_shapely():
    table, _, n_contacts = brick(n_rows=5, n_per_row=4)
    gaps = shapely_gaps(table)
    assert np.count_nonzero(np.triu(gaps < 0.05, k=1)) == n_contacts
