"""Chaining segments into lines (rodvision.detection.refine): the pair searches against all pairs in plain
numpy, and a line broken into pieces among many tiny segments. (Their speed:
benchmarks/detect_speed.py and the hard 12 px/D photos of benchmarks/detect_accuracy.py --full.)"""

import numpy as np
import pandas as pd
import pytest

from rodvision.detection import refine
from rodvision.detection.segments import line_geometry

DIAMETER_PX = 6.0


def _segments(n, seed, box_px=400.0):
    """``n`` segments at random places, along a few directions, short and long."""
    rng = np.random.default_rng(seed)
    return pd.DataFrame({"x_px": rng.uniform(0, box_px, n), "y_px": rng.uniform(0, box_px, n),
                         "angle_deg": rng.choice([0.0, 2.0, 45.0, 90.0], n) + rng.normal(0, 1.5, n),
                         "extent_px": rng.exponential(15.0, n) + 1.0})


def _all_pairs_geometry(x, y, ux, uy, half):
    """Every pair ``i < j``: on one line (within CHAIN_ANGLE_TOL_DEG), the larger lateral offset
    of a centre from the other's line, the gap between their ends along ``i``, and the shortest
    distance between an end of ``i`` and an end of ``j``."""
    i, j = np.triu_indices(len(x), 1)
    aligned = np.abs(ux[i] * ux[j] + uy[i] * uy[j]) >= np.cos(np.deg2rad(refine.CHAIN_ANGLE_TOL_DEG))
    dx, dy = x[j] - x[i], y[j] - y[i]
    lateral = np.maximum(np.abs(-dx * uy[i] + dy * ux[i]), np.abs(-dx * uy[j] + dy * ux[j]))
    gap = np.abs(dx * ux[i] + dy * uy[i]) - half[i] - half[j]
    ends = [(x - s * half * ux, y - s * half * uy) for s in (-1, 1)]
    ends_apart = np.min([np.hypot(ex[j] - fx[i], ey[j] - fy[i]) for fx, fy in ends for ex, ey in ends], axis=0)
    return i, j, aligned, lateral, gap, ends_apart


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_collinear_links_are_every_pair_with_near_ends_on_one_line(seed):
    lines = line_geometry(_segments(400, seed, box_px=150.0), "extent_px")
    i, j, aligned, lateral, gap, ends_apart = _all_pairs_geometry(*lines)
    linked = (aligned & (lateral <= refine.CHAIN_OFFSET_TOL_D * DIAMETER_PX) & (gap <= refine.CHAIN_GAP_D * DIAMETER_PX)
              & (gap >= -0.5 * DIAMETER_PX) & (ends_apart <= (refine.CHAIN_GAP_D + 0.5) * DIAMETER_PX))
    got_i, got_j, got_gap = refine._collinear_links(*lines, DIAMETER_PX)
    assert linked.sum() > 20
    order = np.lexsort((j[linked], i[linked]))
    np.testing.assert_array_equal(got_i, i[linked][order])
    np.testing.assert_array_equal(got_j, j[linked][order])
    np.testing.assert_allclose(got_gap, gap[linked][order], rtol=0, atol=1e-9)


@pytest.mark.parametrize("seed", [1, 2])
def test_side_by_side_pairs_are_every_overlapping_pair_off_line_within_a_group(seed):
    lines = line_geometry(_segments(300, seed), "extent_px")
    reach = np.random.default_rng(seed).integers(0, 40, 300)
    i, j, aligned, lateral, gap, _ = _all_pairs_geometry(*lines)
    x, y, half = lines[0], lines[1], lines[4]
    radius_px = 2.0 * half[np.bincount(reach)[reach] > 1].max() + DIAMETER_PX
    apart = ((reach[i] == reach[j]) & (np.hypot(x[j] - x[i], y[j] - y[i]) <= radius_px) & (gap < -0.5 * DIAMETER_PX)
             & ~(aligned & (lateral <= refine.CHAIN_OFFSET_TOL_D * DIAMETER_PX)))
    expected = {}
    for a, b in zip(i[apart].tolist(), j[apart].tolist()):
        expected.setdefault(a, set()).add(b)
        expected.setdefault(b, set()).add(a)
    assert len(expected) > 10
    assert refine._side_by_side_pairs(*lines, reach, DIAMETER_PX) == expected


def test_a_line_broken_into_pieces_among_many_tiny_segments_chains_as_one():
    # 60 000 segments 3 px long at random across 1500 x 1500 px (about 230 ends within reach of
    # each end, 12 px/D), and one line of 40 fragments 10 px long with 5 px gaps along y = 755.
    rng = np.random.default_rng(4)
    n = 60_000
    noise = pd.DataFrame({"x_px": rng.uniform(0, 1500, n), "y_px": rng.uniform(0, 1500, n),
                          "angle_deg": rng.uniform(-90, 90, n), "extent_px": 3.0})
    line = pd.DataFrame({"x_px": 100.0 + 15.0 * np.arange(40), "y_px": 755.0, "angle_deg": 0.0, "extent_px": 10.0})
    segments = pd.concat([line, noise], ignore_index=True)
    chain = refine.chain_segments(segments, 12.0)
    assert len(np.unique(chain[:40])) == 1
