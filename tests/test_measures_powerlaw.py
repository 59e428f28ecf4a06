"""Power-law fits: a synthetic Pareto sample, the `powerlaw` package, and the bootstrap."""

import warnings

import numpy as np
import pytest

from rodsim.errors import InputError
from rodvision.measures import fit_power_law

BETA = 2.37  # the paper's void exponent


def pareto(n, beta, xmin, rng):
    """Continuous power-law sample: density (beta - 1) / xmin (x / xmin)^-beta above xmin."""
    return xmin * (1.0 - rng.random(n)) ** (-1.0 / (beta - 1.0))


def with_body(seed, n_tail=800, n_body=200, xmin=0.5):
    """A power-law tail above xmin and a uniform body below it, as void areas look."""
    rng = np.random.default_rng(seed)
    return np.concatenate([pareto(n_tail, BETA, xmin, rng), rng.uniform(0.0, xmin, n_body) + 1e-6])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pareto_exponent_comes_back_within_two_standard_errors(seed):
    sample = pareto(1500, BETA, 0.01, np.random.default_rng(seed))
    fit = fit_power_law(sample, n_bootstrap=0)
    assert abs(fit.exponent - BETA) < 2 * fit.exponent_err
    assert fit.exponent_err == pytest.approx((fit.exponent - 1) / np.sqrt(fit.n_tail))
    fixed = fit_power_law(sample, xmin=0.01, n_bootstrap=0)
    assert fixed.n_tail == 1500
    assert abs(fixed.exponent - BETA) < 2 * fixed.exponent_err


def test_agrees_with_the_powerlaw_package():
    powerlaw = pytest.importorskip("powerlaw")
    sample = with_body(seed=3)
    fit = fit_power_law(sample, n_bootstrap=0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reference = powerlaw.Fit(sample, parameter_ranges={"alpha": [1.0001, 10.0]}, verbose=False)
        lr_lognormal, p_lognormal = reference.distribution_compare("power_law", "lognormal")
        lr_exponential, p_exponential = reference.distribution_compare("power_law", "exponential")
    assert fit.xmin == reference.xmin
    assert fit.exponent == pytest.approx(reference.power_law.alpha, rel=1e-10)
    assert fit.exponent_err == pytest.approx(reference.power_law.standard_err, rel=1e-10)
    assert fit.ks_distance == pytest.approx(reference.power_law.D, rel=1e-8)
    assert fit.lr_exponential == pytest.approx(lr_exponential, rel=1e-6)
    assert fit.p_exponential == pytest.approx(p_exponential, rel=1e-4)
    # the truncated lognormal is fitted by two different optimisers: same verdict, close numbers
    assert fit.lr_lognormal == pytest.approx(lr_lognormal, abs=0.05)
    assert fit.p_lognormal == pytest.approx(p_lognormal, abs=0.02)


def test_bootstrap_p_value_is_seeded_and_tells_power_laws_from_exponentials():
    rng = np.random.default_rng(4)
    power_law_sample = pareto(400, BETA, 1.0, rng)
    first = fit_power_law(power_law_sample, xmin=1.0, n_bootstrap=100, seed=7)
    assert first.ks_pvalue == fit_power_law(power_law_sample, xmin=1.0, n_bootstrap=100, seed=7).ks_pvalue
    assert first.ks_pvalue > 0.1
    exponential_sample = 1.0 + rng.exponential(1.0, 400)
    rejected = fit_power_law(exponential_sample, xmin=1.0, n_bootstrap=100, seed=7)
    assert rejected.ks_pvalue < 0.01
    assert rejected.lr_exponential < 0 and rejected.p_exponential < 0.01
    assert first.lr_exponential > 0


def test_bootstrap_with_x_min_chosen_again_rarely_rejects_a_power_law():
    # under the null hypothesis the p-value is about uniform: of 8 samples, few fall below 0.1
    p_values = [fit_power_law(with_body(seed, n_tail=200, n_body=70), n_bootstrap=40, seed=1).ks_pvalue for seed in range(8)]
    assert sum(p < 0.1 for p in p_values) <= 2
    assert np.median(p_values) > 0.2


def test_bad_samples_are_refused():
    with pytest.raises(InputError, match="positive"):
        fit_power_law([1.0, -2.0, 3.0])
    with pytest.raises(InputError, match="tail"):
        fit_power_law([1.0, 2.0, 3.0], min_tail=10)
    with pytest.raises(InputError, match="n_bootstrap"):
        fit_power_law(np.arange(1.0, 50.0), n_bootstrap=-1)


def _ks_scan_in_full(sorted_x, min_tail):
    """The x_min scan without any shortcut: every tail's whole KS distance, the smallest kept."""
    best = (-1, np.nan, np.inf)
    for k in range(sorted_x.size - min_tail + 1):
        if k > 0 and sorted_x[k] == sorted_x[k - 1]:
            continue
        tail = sorted_x[k:]
        beta = 1.0 + tail.size / np.log(tail / tail[0]).sum()
        model_cdf = 1.0 - (tail / tail[0]) ** (1.0 - beta)
        steps = np.arange(tail.size)
        distance = np.max(np.maximum(np.abs(model_cdf - steps / tail.size), np.abs((steps + 1.0) / tail.size - model_cdf)))
        if distance < best[2]:
            best = (k, beta, distance)
    return best


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_chosen_x_min_has_the_smallest_ks_distance_of_every_tail(seed):
    # a lognormal body and a power-law tail: the fit's x_min, exponent and KS distance are those
    # of the tail with the smallest KS distance among all of them, each worked out in full
    rng = np.random.default_rng(seed)
    sample = np.concatenate([rng.lognormal(0.0, 1.0, 300), 2.0 * (1.0 - rng.random(200)) ** (-1.0 / 1.5)])
    fit = fit_power_law(sample, n_bootstrap=0, min_tail=10)
    sorted_x = np.sort(sample)
    k, beta, distance = _ks_scan_in_full(sorted_x, 10)
    assert fit.xmin == sorted_x[k] and fit.n_tail == sample.size - k
    assert fit.exponent == pytest.approx(beta, rel=1e-12) and fit.ks_distance == pytest.approx(distance, rel=1e-9)