"""Order parameter, angle distribution, Q_h(h) and Q~_inf on cases with known answers."""

import numpy as np
import pytest

from rodsim.errors import InputError
from rodsim.rodtable import normalize_angle_deg
from rodvision.measures import (
    angle_distribution, order_parameter, order_parameter_of_angles, order_vs_height, q_infinity, q_squared_check,
)
from test_measures_cases import brick, ideal_gas, rod_table


def test_parallel_horizontal_rods_have_q_one():
    q, error = order_parameter(brick()[0])
    assert q == pytest.approx(1.0, abs=1e-12)
    assert error == pytest.approx(0.0, abs=1e-12)


def test_vertical_and_45_degree_rods():
    assert order_parameter(rod_table([0, 5], 5, 90.0, 10))[0] == pytest.approx(-1.0)
    assert order_parameter(rod_table([0, 5], 5, [45.0, -45.0], 10))[0] == pytest.approx(0.0, abs=1e-12)


def test_isotropic_rods_have_q_near_zero_within_its_error():
    q, error = order_parameter(ideal_gas(n=4000, seed=1))
    assert error == pytest.approx(1 / np.sqrt(2 * 4000), rel=0.1)  # var(cos 2 theta) = 1/2
    assert abs(q) < 3 * error


def test_angle_distribution_is_a_density_with_the_contract_edges():
    table = rod_table(0, 0, [90.0, 89.0, -89.0, 0.0, 0.001, -0.001], 10)
    p = angle_distribution(table, bins=18)
    assert p["count"].sum() == 6
    width_rad = np.deg2rad(10.0)
    assert (p["P_per_rad"] * width_rad).sum() == pytest.approx(1.0)
    assert p["count"].iloc[-1] == 2  # (80, 90] holds 89 and 90
    assert p["count"].iloc[0] == 1  # (-90, -80] holds -89
    assert p.loc[p["theta_lo_deg"] == -10.0, "count"].item() == 2  # (-10, 0] holds -0.001 and 0
    assert p.loc[p["theta_lo_deg"] == 0.0, "count"].item() == 1


@pytest.mark.parametrize("seed", [0, 1])
def test_q_infinity_is_the_squared_mean_of_exp_2i_theta(seed):
    rng = np.random.default_rng(seed)
    theta_deg = normalize_angle_deg(rng.normal(0.0, 35.0, 5000))
    distribution = angle_distribution(rod_table(0, 0, theta_deg, 10), bins=360)
    expected = abs(np.mean(np.exp(2j * np.deg2rad(theta_deg)))) ** 2
    # The double integral on the bins equals |<exp 2i theta>|^2 of the bin centres exactly, so
    # it differs from the raw angles by the binning only: |sinc| of the half-bin, < 1e-4 here.
    assert q_infinity(distribution) == pytest.approx(expected, abs=2e-4)
    assert expected == pytest.approx(np.exp(-4 * np.deg2rad(35.0) ** 2), abs=0.03)  # wrapped normal


def test_q_infinity_of_isotropic_and_aligned_piles():
    assert q_infinity(angle_distribution(brick()[0])) == pytest.approx(1.0, abs=1e-12)
    assert q_infinity(angle_distribution(ideal_gas(n=4000, seed=2))) < 0.005


def test_order_vs_height_recovers_layers():
    # horizontal rods low, vertical rods at h = 1.2 L, 45-degree rods at h = 2.6 L
    length = 10.0
    table = rod_table([5, 15, 5, 15, 5, 15], [1.0, 2.0, 12.0, 12.5, 26.0, 26.5], [0, 0, 90, 90, 45, -45], length)
    q_h = order_vs_height(table, dh_L=0.5)
    assert list(q_h["h_lo_L"]) == pytest.approx([0.0, 1.0, 2.5])
    assert list(q_h["Q_h"]) == pytest.approx([1.0, -1.0, 0.0], abs=1e-12)
    assert list(q_h["n_rods"]) == [2, 2, 2]


def test_nonsense_bins_are_refused():
    with pytest.raises(InputError, match="bins"):
        angle_distribution(brick()[0], bins=0)
    with pytest.raises(InputError, match="dh_L"):
        order_vs_height(brick()[0], dh_L=-1)


def test_order_parameter_of_angles_alone():
    q, _ = order_parameter_of_angles([45.0, -45.0, 0.0, 90.0])
    assert q == pytest.approx(0.0)
    assert order_parameter_of_angles([0.0, 0.0])[0] == pytest.approx(1.0)
    assert np.isnan(order_parameter_of_angles([])[0])


def test_q_squared_check_of_isotropic_and_tilted_piles():
    isotropic = q_squared_check(ideal_gas(n=4000, seed=3))
    assert isotropic["Q2_plus_S2"] < 0.003 and abs(isotropic["S"]) < 3 * isotropic["S_err"]
    # all rods at 30 degrees: Q = cos 60, S = sin 60, and Q~_inf = 1 > Q^2 = 1/4
    tilted = q_squared_check(rod_table(np.arange(50.0), 0, 30.0, 10))
    assert tilted["Q_squared"] == pytest.approx(0.25) and tilted["S"] == pytest.approx(np.sqrt(3) / 2)
    assert tilted["Q2_plus_S2"] == pytest.approx(1.0) == q_infinity(angle_distribution(rod_table(np.arange(50.0), 0, 30.0, 10), bins=180))


@pytest.mark.parametrize("seed", [4, 5])
def test_q_squared_check_is_the_unbinned_q_infinity(seed):
    rng = np.random.default_rng(seed)
    table = rod_table(0, 0, normalize_angle_deg(rng.normal(20.0, 30.0, 3000)), 10)
    check = q_squared_check(table)
    assert check["Q2_plus_S2"] == pytest.approx(abs(np.mean(np.exp(2j * np.deg2rad(table["angle_deg"])))) ** 2)
    assert check["Q2_plus_S2"] == pytest.approx(q_infinity(angle_distribution(table, bins=360)), abs=2e-4)
    assert check["S"] > 0.2  # a tilted distribution: Q~_inf well above Q^2
