"""Estimates with uncertainties: the mean over piles or photos, and the bootstrap."""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Estimate:
    """A number we measured, its uncertainty and where the uncertainty comes from.

    Attributes
    ----------
    value : float
        The estimate (NaN if nothing could be measured).
    error : float
        One standard error (NaN if unknown, e.g. from a single sample).
    n : int
        Number of samples (piles or photos) it rests on.
    method : str
        How ``error`` was obtained, in words for the report.
    """

    value: float
    error: float
    n: int
    method: str

    @property
    def is_measured(self):
        """True when the value is a finite number."""
        return bool(np.isfinite(self.value))


def mean_estimate(values, unit="samples", own_errors=None):
    """Mean of per-sample values with its standard error (sample std / sqrt(n)).

    Parameters
    ----------
    values : array_like
        One value per pile or photo; NaNs are left out.
    unit : str
        What a sample is ("piles", "photos"), for :attr:`Estimate.method`.
    own_errors : array_like, optional
        Each sample's own standard error (e.g. of a fit). Used only when a single sample is left,
        where the spread over samples is unknown.

    Returns
    -------
    Estimate
    """
    values = np.asarray(values, dtype=float)
    keep = np.isfinite(values)
    kept = values[keep]
    if kept.size == 0:
        return Estimate(float("nan"), float("nan"), 0, f"no {unit}")
    if kept.size == 1:
        own = np.asarray(own_errors, dtype=float)[keep][0] if own_errors is not None else float("nan")
        method = f"own error of the single {_singular(unit)}" if np.isfinite(own) else f"one {_singular(unit)}: no spread"
        return Estimate(float(kept[0]), float(own), 1, method)
    return Estimate(float(kept.mean()), float(kept.std(ddof=1) / np.sqrt(kept.size)), int(kept.size),
                    f"standard error over {kept.size} {unit}")


def bootstrap_estimate(samples, statistic, unit="samples", n_boot=500, seed=0):
    """``statistic(samples)`` with a bootstrap standard error over the samples.

    Use it for numbers computed from all samples together (a curve averaged over piles and then
    read off), where a per-sample mean would be biased or undefined.

    Parameters
    ----------
    samples : sequence
        Piles or photos (anything ``statistic`` accepts as a list).
    statistic : callable
        Maps a list of samples to a float (NaN when undefined).
    unit : str
        What a sample is, for :attr:`Estimate.method`.
    n_boot : int
        Bootstrap resamples.
    seed : int
        Seed of the resampling, so that a report is reproducible.

    Returns
    -------
    Estimate
    """
    samples = list(samples)
    if not samples:
        return Estimate(float("nan"), float("nan"), 0, f"no {unit}")
    value = float(statistic(samples))
    if len(samples) == 1:
        return Estimate(value, float("nan"), 1, f"one {_singular(unit)}: no spread")
    rng = np.random.default_rng(seed)
    resampled = np.array([statistic([samples[i] for i in rng.integers(0, len(samples), len(samples))])
                          for _ in range(n_boot)], dtype=float)
    resampled = resampled[np.isfinite(resampled)]
    error = float(resampled.std(ddof=1)) if resampled.size > 1 else float("nan")
    return Estimate(value, error, len(samples), f"bootstrap over {len(samples)} {unit}")


def one_pile_estimate(value, n_photos):
    """A number from ``n_photos`` photos of one pile: its value and no interval (NaN error).

    Photos of one pile are not independent samples of piles, so their scatter is no interval
    on what another pile would give.
    """
    return Estimate(float(value), float("nan"), 1, f"one pile, {n_photos} photos: no interval across piles")


def clustered_mean_estimate(values, clusters, unit="photos"):
    """:func:`mean_estimate` over independent piles, of photos some of which show the same pile.

    Parameters
    ----------
    values : array_like
        One value per photo; NaNs are left out.
    clusters : sequence
        One label per photo; photos with the same label show the same pile.
    unit : str
        What a sample is when every photo shows a pile of its own.

    Returns
    -------
    Estimate
        With every label distinct, :func:`mean_estimate` of ``values``. Else each pile's photos
        are averaged first and the standard error is over the piles; with a single pile of
        several photos, :func:`one_pile_estimate`.
    """
    values = np.asarray(values, dtype=float)
    clusters = np.asarray(clusters, dtype=object)
    keep = np.isfinite(values)
    values, clusters = values[keep], clusters[keep]
    labels = list(dict.fromkeys(clusters))
    if len(labels) == values.size:
        return mean_estimate(values, unit)
    means = [values[clusters == label].mean() for label in labels]
    if len(labels) == 1:
        return one_pile_estimate(means[0], values.size)
    pooled = mean_estimate(means, "piles")
    return Estimate(pooled.value, pooled.error, pooled.n,
                    f"standard error over {len(labels)} piles ({values.size} photos, averaged per pile)")


def _singular(unit):
    """``"piles"`` -> ``"pile"``."""
    return unit[:-1] if unit.endswith("s") else unit
