"""The analytic Q~(r) of equally likely non-overlapping orientations: limits and a Monte Carlo check."""

import numpy as np
import pytest
import shapely

from rodvision.measures import analytic_correlation, touching_range


def test_zero_width_limits():
    q = analytic_correlation([1e-4, 1e-3, 0.999, 1.0, 1.5, 3.0])
    assert q[0] == pytest.approx(1.0, abs=1e-6)
    assert q[1] == pytest.approx(1.0, abs=1e-4)
    assert abs(q[2]) < 1e-3
    assert list(q[3:]) == [0.0, 0.0, 0.0]  # segments further apart than L never cross
    assert np.isnan(analytic_correlation(0.0)[0])  # centres coincide: nothing allowed


@pytest.mark.parametrize("shape", ["rectangle", "spherocylinder"])
@pytest.mark.parametrize("alpha", [12.0, 100.0])
def test_finite_width_limits(shape, alpha):
    r_min, r_max = touching_range(alpha, shape)
    assert r_min == pytest.approx(1 / alpha)
    assert r_max == pytest.approx(np.sqrt(1 + 1 / alpha**2) if shape == "rectangle" else 1.0)
    q = analytic_correlation([0.5 * r_min, r_min * (1 + 1e-4), r_max * (1 + 1e-9), 2.0], alpha=alpha, shape=shape)
    assert np.isnan(q[0])  # closer than one diameter: every orientation overlaps
    assert q[1] == pytest.approx(1.0, abs=1e-3)
    assert list(q[2:]) == [0.0, 0.0]
    just_inside = analytic_correlation([r_max * (1 - 1e-3)], alpha=alpha, shape=shape)[0]
    assert just_inside != 0.0 and abs(just_inside) < 0.05


def test_decreases_from_one_and_tends_to_zero_width_curve():
    r = np.linspace(0.05, 0.95, 10)
    zero_width = analytic_correlation(r)
    assert (np.diff(zero_width[:6]) < 0).all()
    np.testing.assert_allclose(analytic_correlation(r, alpha=1000.0, shape="spherocylinder"), zero_width, atol=0.01)


def monte_carlo_correlation(r_L, alpha, n_samples, seed):
    """Q~ by rejection sampling with shapely rectangles: uniform phi and theta, overlaps thrown away."""
    rng = np.random.default_rng(seed)
    diameter = 1.0 / alpha

    def rectangles(x, y, theta):
        corners = np.array([[-0.5, -0.5 * diameter], [0.5, -0.5 * diameter], [0.5, 0.5 * diameter], [-0.5, 0.5 * diameter]])
        cos_t, sin_t = np.cos(theta)[:, None], np.sin(theta)[:, None]
        px = x[:, None] + corners[:, 0] * cos_t - corners[:, 1] * sin_t
        py = y[:, None] + corners[:, 0] * sin_t + corners[:, 1] * cos_t
        return shapely.polygons(np.stack([px, py], axis=2))

    fixed = rectangles(np.zeros(1), np.zeros(1), np.zeros(1))[0]
    phi = rng.uniform(0, 2 * np.pi, n_samples)
    theta = rng.uniform(-np.pi / 2, np.pi / 2, n_samples)
    free = ~shapely.intersects(fixed, rectangles(r_L * np.cos(phi), r_L * np.sin(phi), theta))
    values = np.cos(2 * theta[free])
    return values.mean(), values.std() / np.sqrt(values.size)


@pytest.mark.parametrize("r_L", [0.3, 0.6])
def test_agrees_with_monte_carlo_rejection_by_shapely(r_L):
    expected, error = monte_carlo_correlation(r_L, 12.0, 40000, seed=int(r_L * 10))
    assert analytic_correlation([r_L], alpha=12.0)[0] == pytest.approx(expected, abs=4 * error + 2e-3)
