"""Our estimate of every number the paper quotes, with its uncertainty and a verdict."""

from dataclasses import dataclass

import numpy as np

from rodvision.report.curves import (CORRELATION_THRESHOLD, correlation_length_L, curve_matrix,
                                     pooled_void_areas_L2, summarise_rows)
from rodvision.report.paper import PAPER_NUMBERS, verdict
from rodvision.report.stats import Estimate, bootstrap_estimate, clustered_mean_estimate, one_pile_estimate

LONG_RODS_ALPHA = 50.0  # the paper's <c> is constant from alpha = 50 on
LARGE_ALPHA = 100.0  # piles counted for the asymptote of Q
SHORT_RODS_ALPHA = 2.0  # the paper's <c> = 4.5 is the alpha -> 1 limit; compare only piles this short
VOID_FIT_BOOTSTRAP = 50  # resamples of the photos (piles) for the pooled void exponent's error


@dataclass(frozen=True)
class Comparison:
    """One row of the report's table: the paper's number, ours, and the verdict."""

    paper: object  # rodvision.report.paper.PaperNumber
    ours: Estimate
    basis: str  # which samples ours rests on, in words
    verdict: str


def pooled_void_fit(samples, n_bootstrap=0):
    """The power-law fit of all voids of ``samples`` pooled, or None with too few voids.

    Returns
    -------
    rodvision.measures.PowerLawFit or None
    """
    from rodsim.errors import InputError
    from rodvision.measures import fit_power_law

    areas_L2 = pooled_void_areas_L2(samples)
    try:
        return fit_power_law(areas_L2, n_bootstrap=n_bootstrap)
    except InputError:
        return None


def _pooled_void_exponent(samples):
    fit = pooled_void_fit(samples)
    return np.nan if fit is None else fit.exponent


def _by_pile(samples):
    """The samples grouped by the pile they show (:attr:`Sample.pile_key`), in order."""
    groups = {}
    for sample in samples:
        groups.setdefault(sample.pile_key, []).append(sample)
    return list(groups.values())


def _over_piles(samples, statistic, unit, n_boot=500):
    """``statistic`` of all samples, bootstrapped over the piles they show (photos of one pile
    are resampled together); :func:`one_pile_estimate` when they all show one pile."""
    piles = _by_pile(samples)
    if len(piles) == 1 and len(samples) > 1:
        return one_pile_estimate(statistic(samples), len(samples))
    if len(piles) == len(samples):
        return bootstrap_estimate(samples, statistic, unit, n_boot)
    estimate = bootstrap_estimate(piles, lambda chosen: statistic([s for pile in chosen for s in pile]), "piles",
                                  n_boot)
    return Estimate(estimate.value, estimate.error, estimate.n,
                    f"bootstrap over {len(piles)} piles ({len(samples)} photos, resampled per pile)")


def _correlation_length(samples, unit):
    """The correlation length of the samples' mean normalised Q~, bootstrapped over the piles."""
    grid, rows = curve_matrix(samples, "orientational_correlation", "r_L", "Q_tilde_normalised")
    row_of = {sample.name: row for sample, row in zip(samples, rows)}
    return _over_piles(samples, lambda chosen: correlation_length_L(
        summarise_rows("r_L", grid, [row_of[sample.name] for sample in chosen])), unit)


def _scalar(samples, key, unit):
    values = [sample.measures.scalars.get(key, np.nan) for sample in samples]
    return clustered_mean_estimate(values, [sample.pile_key for sample in samples], unit)


def _alphas_text(samples):
    alphas = sorted({sample.alpha for sample in samples})
    return ", ".join(f"{alpha:g}" for alpha in alphas) if alphas else "none"


def our_estimates(selection):
    """Our estimate of each paper number, keyed as :data:`PAPER_NUMBERS`.

    Parameters
    ----------
    selection : rodvision.report.selection.Selection

    Returns
    -------
    dict
        key -> (Estimate, basis in words).
    """
    simulation = selection.simulation
    photos, beside = list(selection.exp_samples), list(selection.sim_samples)
    long_rods = simulation.with_alpha(lambda alpha: alpha >= LONG_RODS_ALPHA)
    large = simulation.with_alpha(lambda alpha: alpha >= LARGE_ALPHA)
    short = simulation.with_alpha(lambda alpha: alpha <= SHORT_RODS_ALPHA)
    largest = simulation.at_alpha(simulation.alphas[-1]) if simulation.alphas else []
    photos_text = f"{len(photos)} photos at α ≈ {_alphas_text(photos)}"
    contact_long = _scalar(long_rods, "contact_number", "piles")
    smallest_text = f" (the sweep's smallest α is {simulation.alphas[0]:g})" if simulation.alphas and not short else ""
    return {
        "packing_fraction_exp": (_scalar(photos, "packing_fraction", "photos"), photos_text + ", bulk window"),
        "Q_exp": (_scalar(photos, "Q", "photos"), photos_text),
        "void_exponent_exp": (_over_piles(photos, _pooled_void_exponent, "photos", VOID_FIT_BOOTSTRAP),
                              photos_text + ", voids pooled, maximum-likelihood fit"),
        "Q_inf_exp": (_scalar(photos, "Q_inf", "photos"), photos_text),
        "Q_inf_sim": (_scalar(beside, "Q_inf", "piles"), f"{len(beside)} piles at α = {_alphas_text(beside)}"),
        "contact_number_long": (contact_long, f"{len(long_rods)} piles, α = {_alphas_text(long_rods)}"),
        "contact_number_short": (_scalar(short, "contact_number", "piles"),
                                 f"{len(short)} piles with α ≤ {SHORT_RODS_ALPHA:g}{smallest_text}"),
        "Q_asymptote_sim": (_scalar(large, "Q", "piles"), f"{len(large)} piles, α = {_alphas_text(large)}"),
        "correlation_length_exp": (_correlation_length(photos, "photos"),
                                   photos_text + f", normalised Q̃ last above {CORRELATION_THRESHOLD:g}"),
        "correlation_length_sim": (_correlation_length(list(simulation.samples), "piles"),
                                   f"{len(simulation.samples)} piles, α = {_alphas_text(simulation.samples)}"),
        "rcm_constant": (Estimate(np.pi * contact_long.value, np.pi * contact_long.error, contact_long.n,
                                  contact_long.method),
                         f"π × ⟨c⟩ of {len(long_rods)} piles, α = {_alphas_text(long_rods)}"),
        "number_density_L2_large": (_scalar(largest, "number_density_L2", "piles"),
                                    f"{len(largest)} piles at α = {_alphas_text(largest)}"),
    }


def comparison_table(selection):
    """Every paper number beside ours, in the order of :data:`PAPER_NUMBERS`.

    Returns
    -------
    list of Comparison
    """
    ours = our_estimates(selection)
    return [Comparison(paper, *ours[paper.key], verdict(ours[paper.key][0], paper)) for paper in PAPER_NUMBERS]
