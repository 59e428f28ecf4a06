"""Orientational correlation Q~(r): known answers and a brute-force pair loop."""

import numpy as np
import pytest

from rodsim.errors import InputError
from rodvision.measures import orientational_correlation
from test_measures_cases import brick, ideal_gas, random_sequential


def brute_force_correlation(table, r_max_L, dr_L):
    """Q~ and pair counts by an explicit loop over every pair (the O(n^2) reference)."""
    x, y = table["x"].to_numpy(), table["y"].to_numpy()
    theta = np.deg2rad(table["angle_deg"].to_numpy())
    length = table["length"].mean()
    n_bins = int(round(r_max_L / dr_L))
    sums, counts = np.zeros(n_bins), np.zeros(n_bins, dtype=int)
    for i in range(len(x)):
        for j in range(i + 1, len(x)):
            r_L = np.hypot(x[i] - x[j], y[i] - y[j]) / length
            if r_L <= r_max_L:
                k = min(int(r_L / dr_L), n_bins - 1)
                sums[k] += np.cos(2 * (theta[i] - theta[j]))
                counts[k] += 1
    return sums, counts


def test_parallel_rods_are_fully_correlated():
    curve = orientational_correlation(brick()[0], r_max_L=3.0, dr_L=0.1)
    filled = curve["pairs"] > 0
    assert filled.sum() > 10
    np.testing.assert_allclose(curve.loc[filled, "Q_tilde"], 1.0, atol=1e-12)
    assert curve["r_L"].iloc[-1] == pytest.approx(2.95)


def test_matches_brute_force_pair_loop():
    table = random_sequential(n=200, seed=5)
    curve = orientational_correlation(table, r_max_L=2.0, dr_L=0.1)
    sums, counts = brute_force_correlation(table, 2.0, 0.1)
    np.testing.assert_array_equal(curve["pairs"], counts)
    np.testing.assert_allclose(curve["Q_tilde"], np.where(counts > 0, sums / np.maximum(counts, 1), np.nan))


def test_isotropic_rods_are_uncorrelated_beyond_one_length():
    curve = orientational_correlation(ideal_gas(n=3000, seed=4), r_max_L=3.0, dr_L=0.5)
    beyond = curve[curve["r_lo_L"] >= 1.0]
    # each bin averages cos 2(dtheta) over many pairs: standard error sqrt(1 / (2 pairs))
    error = np.sqrt(0.5 / beyond["pairs"])
    assert (np.abs(beyond["Q_tilde"]) < 4 * error).all()


def test_normalised_curve_uses_q_inf():
    curve = orientational_correlation(random_sequential(n=200, seed=6), r_max_L=1.0, dr_L=0.1, q_inf=0.2)
    np.testing.assert_allclose(curve["Q_tilde_normalised"], (curve["Q_tilde"] - 0.2) / 0.8)


def test_invariant_under_translation_and_mirror():
    table = random_sequential(n=200, seed=7)
    moved = table.assign(x=table["x"] + 123.4, y=table["y"] - 56.7)
    mirrored = table.assign(x=-table["x"], angle_deg=np.where(table["angle_deg"] == 90.0, 90.0, -table["angle_deg"]))
    reference = orientational_correlation(table)
    for other in (moved, mirrored):
        curve = orientational_correlation(other)
        np.testing.assert_array_equal(curve["pairs"], reference["pairs"])
        np.testing.assert_allclose(curve["Q_tilde"], reference["Q_tilde"], atol=1e-12)


def test_nonsense_parameters_are_refused():
    with pytest.raises(InputError, match="dr_L"):
        orientational_correlation(brick()[0], dr_L=0)
