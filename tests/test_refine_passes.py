"""The numba passes of rodvision.detection.refine and the bookkeeping of rodvision.detection.detect against plain
numpy (each written the obvious way), on random inputs: positions along the chains, each
point's run, the grid of segment ends, the line levels beside the lines, the near pairs of
the lines kept after the crossing clashes, and the walk out to the end of a rod's dark body."""

import numpy as np
import pandas as pd
import pytest

from rodvision.detection import candidates, overlaps, refine
from rodvision.detection.ridges import sample_bilinear


@pytest.mark.parametrize("seed", [1, 2])
def test_positions_along_and_extents_are_those_of_the_chain_lines(seed):
    rng = np.random.default_rng(seed)
    n_chains, n = 30, 2000
    chain = rng.integers(0, n_chains - 2, n)  # the last two chains hold no point
    x, y = rng.uniform(0, 500, n), rng.uniform(0, 500, n)
    mx, my = rng.uniform(0, 500, n_chains), rng.uniform(0, 500, n_chains)
    theta = rng.uniform(0, np.pi, n_chains)
    ux, uy = np.cos(theta), np.sin(theta)
    along, s_min, s_max = refine._positions_along(x, y, chain, mx, my, ux, uy)
    expected = (x - mx[chain]) * ux[chain] + (y - my[chain]) * uy[chain]
    assert np.array_equal(along, expected)
    for c in range(n_chains):
        mine = expected[chain == c]
        assert s_min[c] == (mine.min() if mine.size else np.inf)
        assert s_max[c] == (mine.max() if mine.size else -np.inf)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_each_point_belongs_to_the_run_of_its_chain_that_covers_it(seed):
    rng = np.random.default_rng(seed)
    n_chains = 40
    # Runs in order of chain and of position along it, not overlapping; some chains have none.
    run_chain, s_first, s_last = [], [], []
    for c in range(n_chains):
        edges = np.sort(rng.uniform(-100, 100, 2 * rng.integers(0, 4)))
        run_chain += [c] * (edges.size // 2)
        s_first += list(edges[0::2])
        s_last += list(edges[1::2])
    run_chain, s_first, s_last = np.array(run_chain, np.int64), np.array(s_first), np.array(s_last)
    chain = rng.integers(0, n_chains, 3000)
    along = rng.uniform(-120, 120, chain.size)
    # Some points exactly on a run's ends: both ends belong to the run.
    ends = rng.integers(0, run_chain.size, 50)
    chain[:50], along[:50] = run_chain[ends], np.where(rng.random(50) < 0.5, s_first[ends], s_last[ends])
    point_run, n_points = refine._point_runs(chain, along, run_chain, s_first, s_last, n_chains)
    covers = ((run_chain[None, :] == chain[:, None]) & (s_first[None, :] <= along[:, None])
              & (along[:, None] <= s_last[None, :]))
    assert covers.sum(axis=1).max() <= 1
    expected = np.where(covers.any(axis=1), np.argmax(covers, axis=1), -1)
    assert np.array_equal(point_run, expected)
    assert np.array_equal(n_points, np.bincount(expected[expected >= 0], minlength=run_chain.size))


@pytest.mark.parametrize("seed", range(5))
def test_grid_cells_order_the_ends_stably_cell_by_cell(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 2000))
    px, py = rng.uniform(0, 300, n), rng.uniform(0, 200, n)
    px[: n // 3] = np.round(px[: n // 3] / 7.0) * 7.0  # many ends in one cell
    key, order, first, width = refine._cells_of(px, py, float(rng.uniform(2.0, 40.0)))
    assert np.array_equal(order, np.argsort(key, kind="stable"))
    assert np.array_equal(first, np.searchsorted(key[order], np.arange(first.size)))
    assert key.max() + width + 2 < first.size  # every cell the pair search looks at is in the grid


def _rods(n, seed):
    rng = np.random.default_rng(seed)
    return pd.DataFrame({"x_px": rng.uniform(0, 200, n), "y_px": rng.uniform(0, 200, n),
                         "angle_deg": rng.uniform(-90, 90, n), "length_px": rng.uniform(5, 60, n)})


def test_line_levels_beside_the_lines_are_those_of_the_lines_moved_across():
    rods = _rods(300, 1)
    image = np.random.default_rng(2).random((220, 220)).astype(np.float32)
    offsets_px = np.array([4.0, -4.0, 2.5, -2.5])
    levels = candidates.median_along_middle(image, rods, offsets_px)
    assert levels.shape == (4, len(rods))
    for offset_px, level in zip(offsets_px, levels):
        assert np.array_equal(level, candidates.median_along_middle(image, overlaps.moved_across(rods, offset_px)))
    assert candidates.median_along_middle(image, rods.iloc[:0], offsets_px).shape == (4, 0)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_near_pairs_of_the_lines_kept_are_those_found_among_them(seed):
    rods = _rods(400, seed)
    near = overlaps.lines_and_near_pairs(rods, 6.0)
    kept = np.random.default_rng(seed).random(len(rods)) < 0.6
    kept[np.argmax(rods["length_px"].to_numpy())] = False  # the reach shrinks
    lines, i, j = overlaps.near_pairs_kept(near, kept, 6.0)
    expected_lines, expected_i, expected_j = overlaps.lines_and_near_pairs(rods[kept].reset_index(drop=True), 6.0)
    for got, expected in zip(lines, expected_lines):
        assert np.array_equal(got, expected)
    assert set(zip(i.tolist(), j.tolist())) == set(zip(expected_i.tolist(), expected_j.tolist()))


@pytest.mark.parametrize("with_inside", [False, True])
def test_first_bright_steps_are_those_of_every_step_sampled_at_once(with_inside):
    rng = np.random.default_rng(4)
    n = 300
    smoothed = rng.random((120, 120)).astype(np.float32) * 0.3
    smoothed[rng.random((120, 120)) < 0.05] = 1.0  # bright specks here and there
    inside = np.ones((120, 120), np.float32)
    inside[:, :10] = 0.0
    x, y = rng.uniform(0, 120, n), rng.uniform(0, 120, n)
    theta = rng.uniform(0, np.pi, n)
    ux, uy, start = np.cos(theta), np.sin(theta), rng.uniform(0, 10, n)
    reach = rng.uniform(0, 60, n)
    steps = np.arange(1.0, np.ceil(reach.max()) + 2.0)
    cut = rng.uniform(0.2, 0.9, n)
    inside = inside if with_inside else None
    got = candidates.first_bright_steps(smoothed, inside, x, y, ux, uy, start, steps, cut, reach)
    s = start[:, None] + steps[None, :]
    xs, ys = x[:, None] + s * ux[:, None], y[:, None] + s * uy[:, None]
    bright = (sample_bilinear(smoothed, xs, ys) >= cut[:, None]) | (steps[None, :] > reach[:, None])
    if with_inside:
        bright |= sample_bilinear(inside, xs, ys) < 0.5
    assert np.array_equal(got, np.argmax(bright, axis=1))
    assert (got > 8).any()  # some lines walked on past the first few steps


@pytest.mark.parametrize("diameter_px", [8.0, 40.0])
def test_smoothed_profiles_of_two_lines_do_not_mix(diameter_px):
    """The Gaussian along the profiles (sigma PROFILE_SMOOTHING_D diameters) leaves each line's
    profile as if it had been smoothed alone, however wide the rods: a strong line's smoothing
    never reaches the next line's samples (at 40 px rods it once did, across a fixed gap)."""
    from types import SimpleNamespace

    smoothed = np.zeros((300, 400), np.float32)
    smoothed[[100, 200]] = 1.0  # both lines brighter than their flanks: their strength counts
    strength = np.zeros_like(smoothed)
    strength[100] = 1.0  # the first line is strong, the second carries no strength at all
    field = SimpleNamespace(smoothed=smoothed, strength=strength)
    n_samples = np.array([400, 400])
    smoothing = refine.PROFILE_SMOOTHING_D * diameter_px / refine.PROFILE_STEP_PX
    profile, _, first = refine._line_profiles(field, np.array([200.0, 200.0]), np.array([100.0, 200.0]),
                                              np.ones(2), np.zeros(2), np.full(2, -100.0), n_samples, 5.0,
                                              smoothing)
    assert np.all(profile[first[1]:first[1] + n_samples[1]] == 0.0)
    assert profile[first[0] + n_samples[0] // 2] == pytest.approx(1.0)
