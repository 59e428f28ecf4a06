"""Which photos and which simulated piles the report sets beside the paper's numbers and figures."""

from dataclasses import dataclass

import numpy as np

PAPER_EXPERIMENT_ALPHA = 12.0  # the paper's acrylic rods: L = 1.9 cm, D = 0.16 cm
PAPER_VOID_SIMULATION_ALPHA = 20.0  # the simulated voids of the paper's Fig. 5


@dataclass(frozen=True)
class Selection:
    """The two inputs and the samples compared with the paper.

    Attributes
    ----------
    experiment, simulation : rodvision.report.inputs.Source
    exp_alpha : float or None
        The photos' aspect ratio closest to the paper's 12 (None without photos).
    exp_samples : list of Sample
        The photos at ``exp_alpha``: the experiment of figures 1 to 5 and of the table.
    sim_alpha : float or None
        The simulated aspect ratio closest (in log alpha) to ``exp_alpha``; without photos, the
        one closest to the paper's 20 (None without piles).
    sim_samples : list of Sample
        The piles at ``sim_alpha``: the simulation set beside the experiment.
    """

    experiment: object
    simulation: object
    exp_alpha: float | None
    exp_samples: list
    sim_alpha: float | None
    sim_samples: list


def _closest(alphas, target):
    return min(alphas, key=lambda alpha: abs(np.log(alpha / target))) if alphas else None


def select(experiment, simulation):
    """The :class:`Selection` of two :class:`~rodvision.report.inputs.Source` objects."""
    exp_alpha = _closest(experiment.alphas, PAPER_EXPERIMENT_ALPHA)
    sim_alpha = _closest(simulation.alphas, exp_alpha if exp_alpha is not None else PAPER_VOID_SIMULATION_ALPHA)
    return Selection(
        experiment=experiment,
        simulation=simulation,
        exp_alpha=exp_alpha,
        exp_samples=experiment.at_alpha(exp_alpha) if exp_alpha is not None else [],
        sim_alpha=sim_alpha,
        sim_samples=simulation.at_alpha(sim_alpha) if sim_alpha is not None else [],
    )
