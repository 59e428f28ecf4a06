"""Continuous power-law fit of a sample, after Clauset, Shalizi & Newman (SIAM Rev. 51, 661, 2009).

The model is the density p(x) = (beta - 1) / x_min (x / x_min)^(-beta) for x >= x_min, so
``exponent`` is beta, the exponent of the density V(A) (the CCDF falls as x^(1 - beta)).
x_min minimises the Kolmogorov-Smirnov distance between the tail and its fitted model; the
bootstrap p-value is the semi-parametric one of Clauset et al. section 4.1; the likelihood
ratio tests against a lognormal and an exponential tail are Vuong's (section 5.1).
"""

from dataclasses import asdict, dataclass

import numpy as np
from scipy import optimize, special
from tqdm import tqdm

from rodsim.errors import InputError
from rodsim.jit import kernel


@dataclass(frozen=True)
class PowerLawFit:
    """The result of :func:`fit_power_law`.

    ``lr_lognormal`` and ``lr_exponential`` are Vuong's log-likelihood ratio R (positive favours
    the power law) and ``p_lognormal``, ``p_exponential`` the significance of its sign.
    """

    exponent: float
    exponent_err: float
    xmin: float
    n_tail: int
    n_total: int
    ks_distance: float
    ks_pvalue: float
    n_bootstrap: int
    seed: int
    lr_lognormal: float
    p_lognormal: float
    lr_exponential: float
    p_exponential: float

    def to_dict(self, prefix=""):
        """The fields as a plain dict, each key prefixed (e.g. ``"void_"``)."""
        return {f"{prefix}{key}": value for key, value in asdict(self).items()}


@kernel
def _point_distance(log_x, k, n_tail, log_xmin, beta, i):
    """The KS distance at the ``i``-th point of the tail ``x[k:]``: between the model CDF there
    and the empirical CDF on either side of the step."""
    model_cdf = 1.0 - np.exp((1.0 - beta) * (log_x[i] - log_xmin))
    return max(abs(model_cdf - (i - k) / n_tail), abs((i - k + 1.0) / n_tail - model_cdf))


@kernel
def _tail_ks(log_x, suffix_log, k, log_xmin, best_d, probe=-1):
    """MLE beta of the tail ``x[k:]`` of an ascending sample above x_min, and its KS distance;
    the distance is only computed until it reaches ``best_d`` (then that tail cannot win).

    ``probe`` is a point to look at first (where the previous tail gave up, usually where this
    one gives up too), or -1; the point where this tail gave up is returned for the next one.
    Looking there first changes no result: the distance is a maximum over the points.

    Returns
    -------
    (float, float, int)
        beta, the KS distance (inf once it reaches ``best_d``) and the probe for the next tail.
    """
    n_tail = log_x.size - k
    log_sum = suffix_log[k] - n_tail * log_xmin
    if n_tail == 0 or log_sum <= 0.0:
        return np.nan, np.inf, probe
    beta = 1.0 + n_tail / log_sum
    if k <= probe < log_x.size and _point_distance(log_x, k, n_tail, log_xmin, beta, probe) >= best_d:
        return beta, np.inf, probe
    distance = 0.0
    for i in range(k, log_x.size):
        distance = max(distance, _point_distance(log_x, k, n_tail, log_xmin, beta, i))
        if distance >= best_d:
            return beta, np.inf, i
    return beta, distance, probe


def _suffix_sums(log_x):
    """``suffix_log[i]``: the sum of ``log_x[i:]``, each taken from the end (``log_x.size + 1``
    entries, the last 0)."""
    return np.append(np.cumsum(log_x[::-1])[::-1], 0.0)


@kernel
def _ks_scan(sorted_x, log_x, suffix_log, min_tail):
    """For each distinct x_min leaving at least ``min_tail`` points: the MLE beta and the KS
    distance of the tail; return (best index, beta, KS) for the smallest KS distance.
    ``log_x``: the logarithms of ``sorted_x``, ``suffix_log``: their :func:`_suffix_sums`.

    A coarse pass over every 16th candidate first finds a good distance, so that the full pass
    can abandon most tails after a few points, each tail first looked at where the one before
    gave up; the minimum found is the same. Both passes go from the smallest tail to the
    largest: the distance usually falls as the tail shrinks towards the part that follows the
    power law, and taken the other way each such step would be a new best, its tail scanned to
    the end. Of two tails at exactly the same distance the smaller is kept.
    """
    n = sorted_x.size
    best_k, best_beta, best_d = -1, np.nan, np.inf
    probe = np.int64(-1)  # not the literal -1, for which numba would compile _tail_ks once more
    for stride in (16, 1):
        for k in range((n - min_tail) // stride * stride, -1, -stride):
            if k > 0 and sorted_x[k] == sorted_x[k - 1]:
                continue
            beta, distance, probe = _tail_ks(log_x, suffix_log, k, log_x[k], best_d, probe)
            if distance < best_d:
                best_k, best_beta, best_d = k, beta, distance
    return best_k, best_beta, best_d


def _fit_tail(sorted_x, min_tail):
    """(x_min, beta, KS distance, n_tail) of the best x_min of an ascending sample."""
    log_x = np.log(sorted_x)
    k, beta, distance = _ks_scan(sorted_x, log_x, _suffix_sums(log_x), min_tail)
    if k < 0:
        return np.nan, np.nan, np.nan, 0
    return sorted_x[k], beta, distance, sorted_x.size - k


def _fit_above(sorted_x, xmin):
    """(x_min, beta, KS distance, n_tail) of the tail above a given x_min."""
    k = int(np.searchsorted(sorted_x, xmin, side="left"))
    log_x = np.log(sorted_x)
    beta, distance, _ = _tail_ks(log_x, _suffix_sums(log_x), k, np.log(xmin), np.inf)
    return xmin, beta, distance, sorted_x.size - k


def _bootstrap_pvalue(sorted_x, fit, n_bootstrap, min_tail, fixed_xmin, rng, progress):
    """Fraction of synthetic samples whose own fit is at least as far, by KS distance, from its
    model as the data's (Clauset et al. section 4.1). A synthetic sample draws, point by point,
    from the fitted power law with probability n_tail / n and else from the data below x_min;
    its x_min is chosen again by the KS distance, unless ``fixed_xmin``."""
    if n_bootstrap == 0:
        return np.nan
    xmin, beta, ks_distance, n_tail = fit
    body = sorted_x[sorted_x < xmin]
    n = n_tail if fixed_xmin else sorted_x.size
    exceed = 0
    for _ in tqdm(range(n_bootstrap), desc="power-law bootstrap", disable=not progress, leave=False):
        n_synthetic_tail = n if fixed_xmin or body.size == 0 else rng.binomial(n, n_tail / n)
        tail = xmin * (1.0 - rng.random(n_synthetic_tail)) ** (-1.0 / (beta - 1.0))
        sample = np.sort(np.concatenate([tail, rng.choice(body, n - n_synthetic_tail)]) if n > n_synthetic_tail else tail)
        refit = _fit_above(sample, xmin) if fixed_xmin else _fit_tail(sample, min_tail)
        exceed += refit[2] >= ks_distance
    return exceed / n_bootstrap


def _vuong(log_like_a, log_like_b):
    """Vuong's ratio R = sum(l_a - l_b) and the two-sided p-value of its sign."""
    difference = log_like_a - log_like_b
    spread = difference.std()
    ratio = float(difference.sum())
    if spread == 0:
        return ratio, 1.0
    return ratio, float(special.erfc(abs(ratio) / (np.sqrt(2.0 * difference.size) * spread)))


def _lognormal_log_like(tail, xmin):
    """Per-point log-likelihood of the maximum-likelihood lognormal truncated at x_min."""
    log_tail = np.log(tail)
    log_xmin = np.log(xmin)

    def log_like(params):
        mu, sigma = params[0], np.exp(params[1])
        z = (log_tail - mu) / sigma
        log_survival = special.log_ndtr((mu - log_xmin) / sigma)
        return -0.5 * z**2 - np.log(sigma * np.sqrt(2.0 * np.pi)) - log_tail - log_survival

    # On power-law data the optimum runs off towards mu -> -inf, sigma -> inf, where the
    # likelihood is flat: the bounds keep the search finite.
    start = np.array([log_tail.mean(), np.log(max(log_tail.std(), 1e-3))])
    bounds = [(log_xmin - 1000.0, log_tail.max() + 5.0), (np.log(1e-3), np.log(100.0))]
    best = optimize.minimize(lambda p: -log_like(p).sum(), start, method="Nelder-Mead", bounds=bounds,
                             options={"maxiter": 3000})
    return log_like(best.x)


def power_law_log_like(tail, xmin, beta):
    """Per-point log-likelihood of the continuous power law of exponent beta above x_min."""
    return np.log((beta - 1.0) / xmin) - beta * np.log(tail / xmin)


def fit_power_law(values, xmin=None, n_bootstrap=200, seed=0, min_tail=10, progress=False):
    """Maximum-likelihood continuous power-law fit of a positive sample (e.g. void areas).

    Parameters
    ----------
    values : array_like
        The sample; positive and finite (any unit: x_min comes back in the same one).
    xmin : float, optional
        Fix the lower end of the tail instead of choosing it by the KS distance.
    n_bootstrap : int
        Synthetic samples for the goodness-of-fit p-value (0 skips it: ``ks_pvalue`` NaN).
    seed : int
        Seed of the bootstrap's random generator.
    min_tail : int
        Fewest points a candidate tail may hold.
    progress : bool
        Show a progress bar over the bootstrap.

    Returns
    -------
    PowerLawFit
        ``exponent`` beta of the density, ``exponent_err`` = (beta - 1) / sqrt(n_tail),
        ``ks_pvalue`` (a power law is ruled out when it is small, say < 0.1), and the
        likelihood-ratio tests.

    Raises
    ------
    InputError
        The sample has a non-positive or non-finite value, or fewer than ``min_tail`` points
        in its tail; or a parameter is nonsense.
    """
    values = np.asarray(values, dtype=float).ravel()
    if int(min_tail) != min_tail or min_tail < 2:
        raise InputError(f"min_tail: must be an integer of at least 2, got {min_tail!r}")
    if int(n_bootstrap) != n_bootstrap or n_bootstrap < 0:
        raise InputError(f"n_bootstrap: must be a non-negative integer, got {n_bootstrap!r}")
    if not np.isfinite(values).all() or (values <= 0).any():
        raise InputError("values: a power-law sample must be positive and finite")
    sorted_x = np.sort(values)
    fixed_xmin = xmin is not None
    if fixed_xmin and (not np.isfinite(xmin) or xmin <= 0):
        raise InputError(f"xmin: must be a positive number, got {xmin!r}")
    fit = _fit_above(sorted_x, float(xmin)) if fixed_xmin else _fit_tail(sorted_x, int(min_tail))
    xmin, beta, ks_distance, n_tail = fit
    if n_tail < min_tail or not np.isfinite(beta):
        raise InputError(f"values: a power-law fit needs a tail of at least {min_tail} points, got {n_tail}")
    tail = sorted_x[sorted_x >= xmin]
    rng = np.random.default_rng(seed)
    p_value = _bootstrap_pvalue(sorted_x, fit, int(n_bootstrap), int(min_tail), fixed_xmin, rng, progress)
    power_law = power_law_log_like(tail, xmin, beta)
    exponential = np.log(1.0 / (tail - xmin).mean()) - (tail - xmin) / (tail - xmin).mean()
    lr_lognormal, p_lognormal = _vuong(power_law, _lognormal_log_like(tail, xmin))
    lr_exponential, p_exponential = _vuong(power_law, exponential)
    return PowerLawFit(
        exponent=float(beta),
        exponent_err=float((beta - 1.0) / np.sqrt(n_tail)),
        xmin=float(xmin),
        n_tail=int(n_tail),
        n_total=int(values.size),
        ks_distance=float(ks_distance),
        ks_pvalue=float(p_value),
        n_bootstrap=int(n_bootstrap),
        seed=int(seed),
        lr_lognormal=lr_lognormal,
        p_lognormal=p_lognormal,
        lr_exponential=lr_exponential,
        p_exponential=p_exponential,
    )
