"""The sensitivity study section of the report: read a ``rodsim study`` folder's tables.

The study's own statistics (:mod:`rodsim.study`: ``summary.csv`` with each cell's mean and 95 %
interval, ``effects.csv`` with each knob value's effect against the baseline) are drawn as they
are; the report does not re-measure the study's piles.
"""

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from rodsim.errors import InputError
from rodsim.files import read_json
from rodsim.study import BASELINE, EFFECTS_FILE, STUDY_FILE, STUDY_MEASURES, SUMMARY_FILE

MEASURE_LABELS = {
    "Q": "Q = ⟨cos 2θ⟩", "Q_bulk": "Q in the bulk", "Q_inf": "Q̃∞", "Q2_plus_S2": "Q² + S² (Q̃∞ unbinned)",
    "contact_number": "⟨c⟩ (bulk)", "contact_number_no_rattlers": "⟨c⟩ without rattlers",
    "packing_fraction": "packing fraction φ", "number_density_L2": "N L²", "repose_deg": "angle of repose (°)",
    "void_exponent": "void exponent β",
}


@dataclass(frozen=True)
class Study:
    """A study as written by ``rodsim study``: its record and its two tables.

    Attributes
    ----------
    folder : Path
    info : dict
        ``study.json`` ({} if absent).
    summary, effects : pandas.DataFrame
        ``summary.csv`` and ``effects.csv`` (``value`` read as text).
    """

    folder: Path
    info: dict
    summary: pd.DataFrame
    effects: pd.DataFrame

    @property
    def knobs(self):
        """The knobs varied, in the order of the summary."""
        return [knob for knob in dict.fromkeys(self.summary["knob"]) if knob != BASELINE]

    @property
    def measures(self):
        """The measures of the summary: those of :data:`rodsim.study.STUDY_MEASURES` first, in its order."""
        present = list(dict.fromkeys(self.summary["measure"]))
        return [name for name in STUDY_MEASURES if name in present] + [name for name in present if name not in STUDY_MEASURES]

    def cells(self, knob, measure):
        """The summary rows of the baseline and of one knob's values for one measure, by alpha."""
        rows = self.summary[(self.summary["knob"].isin([BASELINE, knob])) & (self.summary["measure"] == measure)]
        return rows.sort_values("alpha")


def load_study(study_dir):
    """Read a ``rodsim study`` folder.

    Raises
    ------
    InputError
        Not a folder, or without its ``summary.csv`` and ``effects.csv`` (a study not yet run).
    """
    folder = Path(study_dir)
    if not folder.is_dir():
        raise InputError(f"--study {folder}: no such folder")
    tables = []
    for name in (SUMMARY_FILE, EFFECTS_FILE):
        path = folder / name
        if not path.is_file():
            raise InputError(f"--study {folder}: no {name} (run rodsim study to the end first)")
        tables.append(pd.read_csv(path, dtype={"value": str, "knob": str, "measure": str}))
    info = read_json(folder / STUDY_FILE) if (folder / STUDY_FILE).is_file() else {}
    return Study(folder, info, *tables)


def effect_rows(study):
    """The effect table of the report: one row per knob value and measure, one cell per alpha.

    Returns
    -------
    (list of str, list of list of str, list of list of str)
        Header, cells (``effect ± half-width of its 95 % interval``; "—" where unknown) and a
        CSS class per cell (``differs`` where the effect exceeds two standard errors).
    """
    alphas = sorted(study.effects["alpha"].unique())
    header = ["knob", "value", "measure"] + [f"α = {alpha:g}" for alpha in alphas]
    cells, classes = [], []
    keyed = study.effects.set_index(["knob", "value", "measure", "alpha"])
    for (knob, value, measure), _ in study.effects.groupby(["knob", "value", "measure"], sort=False):
        row, css = [knob, value, MEASURE_LABELS.get(measure, measure)], ["", "", ""]
        for alpha in alphas:
            found = keyed.loc[(knob, value, measure, alpha)] if (knob, value, measure, alpha) in keyed.index else None
            row.append(_effect_text(found))
            css.append("differs" if found is not None and bool(found["flagged"]) else "")
        cells.append(row)
        classes.append(css)
    return header, cells, classes


def _effect_text(found):
    if found is None or not np.isfinite(found["effect"]):
        return "—"
    half = 0.5 * (found["ci_hi"] - found["ci_lo"])
    return f"{found['effect']:+.3g}" + (f" ± {half:.2g}" if np.isfinite(half) else "")
