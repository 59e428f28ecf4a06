"""The numbers that Stokely, Diacou & Franklin (Phys. Rev. E 67, 051302, 2003) quote, and verdicts."""

from dataclasses import dataclass

import numpy as np

AGREEMENT_SIGMA = 2.0  # a difference within this many combined standard errors counts as agreement


@dataclass(frozen=True)
class PaperNumber:
    """One number quoted in the paper.

    Attributes
    ----------
    key : str
        Our name for it (used to pair it with our estimate).
    quantity : str
        What it is, in words, as the report's table shows it.
    value : float
        The paper's value.
    error : float or None
        The paper's quoted uncertainty, None where it quotes none.
    where : str
        Where the paper says it.
    upper_bound : bool
        The paper states a bound ("within two particle lengths"), not a value: ours agrees when
        it is not above it.
    """

    key: str
    quantity: str
    value: float
    error: float | None
    where: str
    upper_bound: bool = False


PAPER_NUMBERS = (
    PaperNumber("packing_fraction_exp", "packing fraction φ, experiment (α = 12)", 0.68, 0.03,
                "abstract; Sec. III A"),
    PaperNumber("Q_exp", "order parameter Q, experiment", 0.33, 0.05, "Sec. III A"),
    PaperNumber("void_exponent_exp", "void exponent β of V(A) ∝ A^−β, experiment",
                2.37, 0.05, "abstract; Fig. 5"),
    PaperNumber("Q_inf_exp", "Q̃_∞, experiment", 0.16, None, "Sec. III C"),
    PaperNumber("Q_inf_sim", "Q̃_∞, simulation", 0.53, None, "Sec. III C"),
    PaperNumber("contact_number_long", "contact number ⟨c⟩, simulation, α ≥ 50", 3.2, None,
                "Sec. III D; Fig. 8 top"),
    PaperNumber("contact_number_short", "contact number ⟨c⟩, simulation, α → 1", 4.5, None,
                "Fig. 8 caption"),
    PaperNumber("Q_asymptote_sim", "order parameter Q, simulation, large α (α ≥ 100)", 0.3, None,
                "Sec. III D; Fig. 8 bottom"),
    PaperNumber("correlation_length_exp", "correlation length: r / L where normalised Q̃ reaches its asymptote, "
                "experiment (paper: within 2 L)", 2.0, None, "abstract; Figs. 6, 7", upper_bound=True),
    PaperNumber("correlation_length_sim", "correlation length: r / L where normalised Q̃ reaches its asymptote, "
                "simulation, all α (paper: within 2 L)", 2.0, None, "abstract; Fig. 7", upper_bound=True),
    PaperNumber("rcm_constant", "random contact model C = π ⟨c⟩ in N = C L^−2", 10.0, None,
                "Sec. III E"),
    PaperNumber("number_density_L2_large", "N L², simulation, largest α (excluded area 33 % below the RCM's)",
                10.0 / (1.0 - 0.33), None, "Sec. III E; Fig. 9 (≈ 15 = 10 / (1 − 0.33))"),
)


def verdict(ours, paper):
    """A plain verdict on our estimate against the paper's number.

    Parameters
    ----------
    ours : rodvision.report.stats.Estimate
        Our value and standard error.
    paper : PaperNumber

    Returns
    -------
    str
        ``"agrees (0.4 σ)"``, ``"differs by +0.12 (3.1 σ)"``, ``"differs by +0.12
        (uncertainty unknown)"`` or ``"not measured"``. σ is the combined uncertainty: our
        standard error and the paper's quoted one, added in quadrature. For an upper bound a
        value below it ``"agrees (below the bound)"``.
    """
    if not ours.is_measured:
        return "not measured"
    difference = ours.value - paper.value
    if paper.upper_bound and difference <= 0:
        return "agrees (below the bound)"
    combined = np.hypot(ours.error if np.isfinite(ours.error) else 0.0, paper.error or 0.0)
    if not combined > 0:
        return f"differs by {difference:+.3g} (uncertainty unknown)" if difference else "agrees (exactly)"
    sigmas = abs(difference) / combined
    if sigmas <= AGREEMENT_SIGMA:
        return f"agrees ({sigmas:.1f} σ)"
    return f"differs by {difference:+.3g} ({sigmas:.1f} σ)"
