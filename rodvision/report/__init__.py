"""The simulation-versus-experiment report: the paper's figures and numbers, with ours.

:func:`build_report` reads a ``rodvision analyze`` results folder, a ``rodsim sweep`` folder and a
``rodsim study`` folder (any of them may be missing), measures every photo and pile with
:func:`rodvision.measures.measure_pile`, and writes into ``out_dir``:

- ``report.html``: one self-contained page (figures embedded as PNG; opens offline);
- ``figN_<name>.png`` and ``.pdf``: each figure; ``study_<knob>.png`` and ``.pdf`` for a study;
- ``comparison.csv``: the table of the paper's numbers beside ours, with verdicts.
"""

import platform
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import pandas as pd

from rodsim.errors import InputError
from rodsim.files import atomic_output
from rodsim.sweep import sweep_command
from rodvision.report import figures as report_figures
from rodvision.report import html
from rodvision.report.inputs import load_experiment, load_simulation
from rodvision.report.selection import select
from rodvision.report.study import effect_rows, load_study
from rodvision.report.table import comparison_table, pooled_void_fit

REPORT_FILE = "report.html"
TABLE_FILE = "comparison.csv"
PAPER = "K. Stokely, A. Diacou and S. V. Franklin, Two-dimensional packing in prolate granular materials, " \
        "Phys. Rev. E 67, 051302 (2003)"
VERSIONED = ("rodpiles", "numpy", "scipy", "pandas", "numba", "shapely", "opencv-python-headless", "matplotlib",
             "dask")


def build_report(experiment_dir, simulation_dir, out_dir, *, study_dir=None, jobs=1, scheduler=None, progress=True):
    """Measure the inputs and write the report, its figures and its table into ``out_dir``.

    Parameters
    ----------
    experiment_dir : str or Path or None
        A ``rodvision analyze`` results folder (``*.rods.csv``), or None.
    simulation_dir : str or Path or None
        A ``rodsim sweep`` folder, or None.
    out_dir : str or Path
        Created if needed.
    study_dir : str or Path, optional
        A ``rodsim study`` folder: its section (each measure against alpha per knob setting,
        and the table of effects).
    jobs, scheduler :
        Where the piles are measured, as in :func:`rodsim.tasks.map_tasks`.
    progress : bool
        Progress bars while measuring.

    Returns
    -------
    Path
        The HTML report.

    Raises
    ------
    InputError
        A given folder does not exist, or no input holds a single usable pile (nor a study).
    """
    out_dir = Path(out_dir)
    experiment = load_experiment(experiment_dir, jobs, scheduler, progress)
    simulation = load_simulation(simulation_dir, jobs, scheduler, progress)
    study = load_study(study_dir) if study_dir is not None else None
    if not experiment.samples and not simulation.samples and study is None:
        raise InputError("nothing to report: " + "; ".join(experiment.problems + simulation.problems))
    blocks = []
    if experiment.samples or simulation.samples:
        blocks += _comparison_blocks(experiment, simulation, out_dir)
    if study is not None:
        blocks += _study_blocks(study, out_dir)
    report_path = out_dir / REPORT_FILE
    with atomic_output(report_path) as tmp:
        tmp.write_text(html.page("Two-dimensional rod piles: simulation and experiment against the paper", blocks),
                       encoding="utf-8")
    return report_path


def _comparison_blocks(experiment, simulation, out_dir):
    """The sections of the experiment and the sweep against the paper; writes their figures and table."""
    selection = select(experiment, simulation)
    rows = comparison_table(selection)
    void_fits = {"experiment": pooled_void_fit(selection.exp_samples),
                 "simulation": pooled_void_fit(selection.sim_samples)}
    drawn = [
        report_figures.figure_angle_distribution(selection),
        report_figures.figure_order_vs_height(selection),
        report_figures.figure_void_distribution(selection, void_fits),
        report_figures.figure_orientational_correlation(selection),
        report_figures.figure_normalised_correlation(selection),
        report_figures.figure_contact_and_order(selection),
        report_figures.figure_number_density(selection, next(row.ours for row in rows if row.paper.key == "rcm_constant")),
    ]
    blocks = _run_description(selection)
    blocks += _missing(experiment, simulation)
    blocks += [html.heading("The paper's numbers beside ours"), _table_html(rows), html.paragraph(
        "Uncertainties are one standard error: over photos or piles, or a bootstrap over them where the number "
        "comes from all of them together. Photos of one pile are not independent: photos whose render.json names "
        "the same source table or pile, or whose truth tables hold the same rods, count as one pile (their values "
        "averaged, or resampled together), and a number from a single pile rendered several ways carries no "
        "interval. A verdict 'agrees' means the difference is within two combined "
        "standard errors (ours and the paper's, in quadrature); where neither is known it only gives the "
        "difference."), html.paragraph(
        "A check on the paper's own numbers: its Q̃∞ formula equals ⟨cos 2θ⟩² + ⟨sin 2θ⟩², which is Q² for a "
        "P(θ) symmetric about horizontal, as its Fig. 3 shows. The experiment's Q = 0.33 then gives 0.11 (quoted: "
        "0.16), and simulated piles with Q near 0.3, as the paper reports at every α, give about 0.09, not the "
        "quoted 0.53 (that needs Q ≈ 0.73); expect the simulated Q̃∞ row to differ.")]
    blocks.append(html.heading("Figures"))
    for report_figure in drawn:
        if report_figure is not None:
            blocks.append(_save_figure(report_figure, out_dir))
    _write_table_csv(rows, out_dir / TABLE_FILE)
    return blocks


def _study_blocks(study, out_dir):
    """The sensitivity study's section: what was varied, a figure per knob and the table of effects."""
    info = study.info
    blocks = [html.heading("Sensitivity study"), html.paragraph(
        f"From {study.folder} (rodsim study): preset {info.get('preset', 'unknown')}, knobs "
        + "; ".join(f"{knob} = {', '.join(map(str, values))}" for knob, values in info.get("knobs", {}).items())
        + f", {info.get('piles', '?')} piles a cell, root seed {info.get('root_seed', 'unknown')}, fixed options "
        f"{info.get('base_options', {}) or 'none'}. Each knob is varied alone, every other choice the preset's; "
        "pile i of an aspect ratio has the same seed in every setting.")]
    for knob in study.knobs:
        drawn = report_figures.figure_study(study, knob)
        if drawn is not None:
            blocks.append(_save_figure(drawn, out_dir))
    header, cells, classes = effect_rows(study)
    blocks += [html.heading("Effect of each knob", level=3), html.table(header, cells, classes), html.paragraph(
        "Each cell: the knob value's mean less the baseline's at that α, ± the half-width of its 95 % interval "
        "(the two settings' standard errors in quadrature, Student's t with Welch's degrees of freedom). "
        "Shaded: the effect exceeds two standard errors.")]
    return blocks


def _save_figure(report_figure, out_dir):
    """Write a figure as PNG and PDF and return its HTML block (the PNG embedded)."""
    for suffix in (".png", ".pdf"):
        with atomic_output(out_dir / f"{report_figure.stem}{suffix}") as tmp:
            report_figure.figure.savefig(tmp)
    png_bytes = (out_dir / f"{report_figure.stem}.png").read_bytes()
    paper = f" (paper {report_figure.paper_figure})" if report_figure.paper_figure else ""
    caption = f"{report_figure.title}{paper}. {report_figure.caption}"
    return html.figure(report_figure.stem, png_bytes, caption)


def _format(estimate):
    if not estimate.is_measured:
        return "—"
    if not np.isfinite(estimate.error):
        return f"{estimate.value:.3g}"
    return f"{estimate.value:.3g} ± {estimate.error:.2g}"


def _table_html(rows):
    header = ("quantity", "paper", "where in the paper", "ours", "uncertainty from", "ours from", "verdict")
    cells, classes = [], []
    for row in rows:
        paper = f"{row.paper.value:.3g}" + (f" ± {row.paper.error:g}" if row.paper.error is not None else "")
        verdict_class = row.verdict.split(" ")[0] if row.verdict.split(" ")[0] in ("agrees", "differs") else "unknown"
        cells.append((row.paper.quantity, paper, row.paper.where, _format(row.ours), row.ours.method, row.basis,
                      row.verdict))
        classes.append(("", "", "", "", "", "", verdict_class))
    return html.table(header, cells, classes)


def _write_table_csv(rows, path):
    table = pd.DataFrame([{
        "key": row.paper.key, "quantity": row.paper.quantity, "paper_value": row.paper.value,
        "paper_error": row.paper.error, "ours_value": row.ours.value, "ours_error": row.ours.error,
        "ours_n": row.ours.n, "uncertainty_from": row.ours.method, "ours_from": row.basis, "verdict": row.verdict,
    } for row in rows])
    with atomic_output(path) as tmp:
        table.to_csv(tmp, index=False, float_format="%.6g")


def _run_description(selection):
    """The 'what was run' section: inputs, counts, parameters and versions."""
    experiment, simulation, alpha_sim = selection.experiment, selection.simulation, selection.sim_alpha
    blocks = [html.heading("What was run"), html.paragraph(f"Reference: {PAPER}.")]
    if experiment.samples:
        n_rods = [sample.measures.scalars["n_rods"] for sample in experiment.samples]
        counts = ", ".join(f"{len(experiment.at_alpha(alpha))} at α ≈ {alpha:g}" for alpha in experiment.alphas)
        blocks.append(html.paragraph(
            f"Experiment: {len(experiment.samples)} photos from {experiment.folder} (rod tables of rodvision analyze), "
            f"{sum(n_rods)} rods in all ({min(n_rods)}–{max(n_rods)} a photo); {counts} (α: median rod length / "
            f"diameter); {_piles_shown(experiment.samples)}. The photos at α ≈ {selection.exp_alpha:g} are the "
            "experiment of the figures and the table; "
            "the others appear in the figures against α."))
    if simulation.samples:
        info = simulation.info
        blocks.append(html.paragraph(
            f"Simulation: {len(simulation.samples)} piles from {simulation.folder} (rodsim sweep, root seed "
            f"{info.get('root_seed', 'unknown')}, pile options {info.get('pile_options', {}) or 'defaults'}); "
            f"the piles beside the experiment are those at α = {alpha_sim:g}. To rebuild them: {sweep_command(info)}"))
        per_alpha = [(f"{alpha:g}", len(simulation.at_alpha(alpha)),
                      f"{np.mean([s.measures.scalars['n_rods'] for s in simulation.at_alpha(alpha)]):.0f}")
                     for alpha in simulation.alphas]
        blocks.append(html.table(("α", "piles", "mean rods per pile"), per_alpha))
    first = (experiment.samples or simulation.samples)[0].measures.scalars
    blocks.append(html.paragraph(
        "Measures: rodvision.measures.measure_pile on every rod table, with "
        + ", ".join(f"{key} = {first[key]}" for key in ("margin_L", "angle_bins", "dh_L", "r_max_L", "dr_L",
                                                       "void_bins_per_decade") if key in first)
        + "; gap tolerance for contacts and voids " + _gap_tolerances(experiment, simulation) + "."))
    blocks.append(html.paragraph(
        f"Built {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} with Python {platform.python_version()}, "
        + ", ".join(f"{name} {_version(name)}" for name in VERSIONED) + "."))
    return blocks


def _piles_shown(photos):
    """How many piles the photos show, in words (photos with nothing saying so count as their own)."""
    piles = {photo.pile_key for photo in photos}
    known = sum(photo.pile is not None for photo in photos)
    unknown = f"; nothing beside {len(photos) - known} of them says which pile it shows" if known < len(photos) else ""
    if len(piles) == len(photos):
        return "each photo counts as a pile of its own" + unknown
    return f"they show {len(piles)} distinct piles (from render.json and truth tables beside the photos{unknown})"


def _gap_tolerances(experiment, simulation):
    """The gap tolerances used, in words: a range per input."""
    parts = []
    for source in (experiment, simulation):
        tolerances = [sample.measures.scalars["gap_tol_d"] for sample in source.samples]
        if tolerances:
            low, high = min(tolerances), max(tolerances)
            parts.append(f"{source.kind} {low:.3g} D" if low == high else f"{source.kind} {low:.3g}–{high:.3g} D")
    return ", ".join(parts)


def _missing(experiment, simulation):
    """The section on inputs that were missing or files that were skipped (empty if none)."""
    problems = [f"{source.kind}: {problem}" for source in (experiment, simulation) for problem in source.problems]
    if not problems:
        return []
    return [html.heading("Missing or skipped inputs")] + [html.paragraph(problem, "missing") for problem in problems]


def _version(name):
    try:
        return version(name)
    except PackageNotFoundError:
        return "not installed"
