"""Sensitivity studies: one protocol knob at a time around a preset, over aspect ratios.

A study is a set of sweeps that share alphas, piles, root seed and measuring step: the preset
itself (the baseline) and, for each knob, one sweep per value with only that knob changed. Every
pile is a :class:`rodsim.sweep.PileTask` and runs on the sweep's machinery
(:func:`rodsim.sweep.run_pile_tasks`: Dask, resumable by each pile's ``done.json``)::

    study/
      study.json      preset, knobs, alphas, piles, root seed, pile options (for all piles and
                      per alpha), measuring step, per-pile status
      piles.csv       one row per pile: setting, knob, value, alpha, pile, seed, status, measures
      summary.csv     per (knob, value, alpha, measure): n, mean, sd, se and the 95 % interval
      effects.csv     per knob value, alpha and measure: the change from the baseline, its
                      standard error and 95 % interval, flagged where |effect| > 2 standard errors
      baseline/alpha_0010/pile_00/ ...         the preset's piles (as in a sweep folder)
      group_size=20/alpha_0010/pile_00/ ...    one folder per knob value

A knob is any keyword of :func:`rodsim.pile.build_pile`; its value is passed as it is. Pile
``i`` of aspect ratio ``alpha`` has the same seed in every setting (:func:`rodsim.sweep.pile_seed`),
so the settings differ by the knob and not by the draw. The baseline piles are the ``baseline``
rows (knob ``baseline``, value the preset's name).
"""

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from scipy import stats

from rodsim.errors import InputError
from rodsim.files import write_json
from rodsim.sweep import (
    DEFAULT_MEASURE,
    builder_keywords,
    kept_root_seed,
    plan_sweep,
    run_pile_tasks,
    summary_frame,
    task_records,
    write_csv,
)

STUDY_FILE = "study.json"
PILES_FILE = "piles.csv"
SUMMARY_FILE = "summary.csv"
EFFECTS_FILE = "effects.csv"
BASELINE = "baseline"
PROJECT_PRESET = "project"
"""The preset of build_pile's own defaults: no ``protocol`` keyword is passed for it."""
STUDY_MEASURES = ("Q", "Q_bulk", "Q_inf", "Q2_plus_S2", "contact_number", "contact_number_no_rattlers",
                  "packing_fraction", "number_density_L2", "repose_deg", "void_exponent")
"""The measures summarised, of those the measuring step gives (all its numbers if it gives none)."""
BOOKKEEPING = ("alpha", "pile", "seed", "build_time_s", "measure_time_s")
CONFIDENCE = 0.95
FLAG_SIGMA = 2.0


@dataclass(frozen=True)
class Setting:
    """One sweep of a study: the baseline (``knob`` :data:`BASELINE`, ``value`` the preset) or one
    knob at one value."""

    knob: str
    value: object

    @property
    def name(self):
        """The setting's folder: ``baseline`` or ``KNOB=VALUE``."""
        return BASELINE if self.knob == BASELINE else f"{self.knob}={self.value}"

    def pile_options(self, base_options):
        """The build_pile keywords of this setting's piles."""
        return dict(base_options) if self.knob == BASELINE else {**base_options, self.knob: self.value}


def study_settings(preset, knobs):
    """The baseline, then each knob's values in the order given: a list of :class:`Setting`."""
    return [Setting(BASELINE, preset)] + [Setting(knob, value) for knob, values in knobs.items() for value in values]


def preset_options(preset, base_options=None):
    """The build_pile keywords every pile of a study gets: ``protocol=preset`` (none for
    :data:`PROJECT_PRESET`, build_pile's defaults) and ``base_options``."""
    protocol = {} if preset == PROJECT_PRESET else {"protocol": preset}
    return {**protocol, **dict(base_options or {})}


def check_knobs(knobs, options):
    """Refuse knobs that build_pile does not take, that are fixed by ``options``, or without values.

    Raises
    ------
    InputError
        Naming ``--vary`` and the knob.
    """
    if not knobs:
        raise InputError("--vary: give at least one KNOB=V1,V2")
    for knob, values in knobs.items():
        if knob in options:
            raise InputError(f"--vary {knob}: also fixed for every pile ({knob}={options[knob]!r})")
        if not values or len(set(map(repr, values))) != len(values):
            raise InputError(f"--vary {knob}: give distinct values, got {list(values)}")
        for value in values:
            setting = {**options, knob: value}
            if knob not in builder_keywords(setting):
                raise InputError(f"--vary {knob}: not a keyword of build_pile (or of the engine's builder)")
    for keyword in options:
        if keyword not in builder_keywords(options):
            raise InputError(f"{keyword}: not a keyword of build_pile (the preset or a pile option)")


def alpha_key(alpha):
    """How an aspect ratio names its entry of ``alpha_options`` (``"1000"``, ``"12.5"``)."""
    return f"{float(alpha):g}"


def check_alpha_options(alpha_options, alphas, knobs):
    """``alpha_options`` keyed by :func:`alpha_key`, refusing aspect ratios outside ``alphas``
    and keywords that are varied.

    Raises
    ------
    InputError
        Naming ``alpha_options`` and the aspect ratio or keyword.
    """
    keyed = {alpha_key(alpha): dict(options) for alpha, options in (alpha_options or {}).items()}
    unknown = sorted(set(keyed) - {alpha_key(alpha) for alpha in alphas})
    if unknown:
        raise InputError(f"alpha_options: aspect ratio {unknown[0]} is not one of the study's --alpha")
    for key, options in keyed.items():
        varied = sorted(set(options) & set(knobs))
        if varied:
            raise InputError(f"alpha_options {key}: {varied[0]} is a varied knob")
    return keyed


def plan_study(out_dir, preset, knobs, alphas, piles, root_seed, base_options=None, measure=DEFAULT_MEASURE,
               alpha_options=None):
    """The settings of a study and the pile tasks of each.

    ``alpha_options`` (aspect ratio -> build_pile keywords) adds keywords to the piles of one
    aspect ratio in every setting, e.g. a narrower box where rods are long.

    Returns
    -------
    list of (Setting, PileTask)
        Setting by setting, each as :func:`rodsim.sweep.plan_sweep` lists its piles.
    """
    options = preset_options(preset, base_options)
    per_alpha = check_alpha_options(alpha_options, alphas, knobs)
    planned = []
    for setting in study_settings(preset, knobs):
        for task in plan_sweep(Path(out_dir) / setting.name, alphas, piles, root_seed, setting.pile_options(options),
                               measure):
            extra = per_alpha.get(alpha_key(task.alpha))
            planned.append((setting, task if not extra else
                            replace(task, pile_options=setting.pile_options({**options, **extra}))))
    return planned


def run_study(out_dir, knobs, alphas, piles=10, root_seed=None, *, preset=PROJECT_PRESET, base_options=None,
              alpha_options=None, measure=DEFAULT_MEASURE, jobs=1, scheduler=None, progress=True):
    """Build and measure every pile of a study that is not already done; write its tables.

    Parameters
    ----------
    out_dir : str or Path
        The study folder (created if needed). If it already holds a study, its root seed, preset,
        pile options and measuring step are kept; knobs, values and alphas may be added, and
        piles already done are not rebuilt.
    knobs : dict
        Knob (a build_pile keyword) -> its values, e.g. ``{"group_size": [5, 20]}``.
    alphas, piles, root_seed :
        As for :func:`rodsim.sweep.run_sweep`, the same for every setting.
    preset : str
        The protocol around which the knobs vary (:func:`preset_options`).
    base_options : dict, optional
        Further build_pile keywords for every pile (e.g. ``n_rods`` for small piles).
    alpha_options : dict, optional
        Aspect ratio -> further build_pile keywords for its piles in every setting (e.g.
        ``{1000: {"width_d": 4000}}``: a box 4 L wide at alpha 1000); kept like ``base_options``.
    measure : str
        The measuring step, ``"module:function"``.
    jobs, scheduler, progress :
        As in :func:`rodsim.tasks.map_tasks`.

    Returns
    -------
    pandas.DataFrame
        :data:`PILES_FILE`: one row per pile, settings in order, then alpha and pile.
    """
    from rodsim import __version__
    from rodsim.tasks import resolve_function

    out_dir = Path(out_dir)
    knobs = {knob: list(values) for knob, values in knobs.items()}
    base_options = dict(base_options or {})
    check_knobs(knobs, preset_options(preset, base_options))
    alpha_options = check_alpha_options(alpha_options, alphas, knobs)
    for options in alpha_options.values():
        check_knobs(knobs, preset_options(preset, {**base_options, **options}))
    resolve_function(measure, "--measure")
    record_file = out_dir / STUDY_FILE
    root_seed = kept_root_seed(record_file, root_seed, preset=preset, base_options=base_options,
                               alpha_options=alpha_options, measure=measure)
    planned = plan_study(out_dir, preset, knobs, alphas, piles, root_seed, base_options, measure, alpha_options)
    tasks = [task for _, task in planned]
    parameters = {"root_seed": root_seed, "preset": preset, "knobs": knobs,
                  "alphas": list(dict.fromkeys(task.alpha for task in tasks)), "piles": piles,
                  "base_options": base_options, "alpha_options": alpha_options, "measure": measure,
                  "version": __version__}
    start_s = time.perf_counter()
    rows = run_pile_tasks(tasks, jobs=jobs, scheduler=scheduler, progress=progress, before=lambda done: write_json(
        record_file, {**parameters, "state": "running", "tasks": _setting_records(planned, done, out_dir)}))
    table = summary_frame(tasks, rows)
    settings = [setting for setting, _ in planned]
    table.insert(0, "value", [str(setting.value) for setting in settings])
    table.insert(0, "knob", [setting.knob for setting in settings])
    table.insert(0, "setting", [setting.name for setting in settings])
    summary = summarise(table)
    write_csv(table, out_dir / PILES_FILE)
    write_csv(summary, out_dir / SUMMARY_FILE)
    write_csv(effects(summary), out_dir / EFFECTS_FILE)
    write_json(record_file, {**parameters, "state": "finished", "wall_time_s": time.perf_counter() - start_s,
                             "tasks": _setting_records(planned, rows, out_dir)})
    return table


def summarise(piles, measures=STUDY_MEASURES):
    """Mean and 95 % interval of each measure per (knob, value, alpha), over the piles done.

    The interval is mean +- t_{0.975, n - 1} s / sqrt(n), s the sample standard deviation over
    the n piles of the cell that have the measure (NaN when n < 2).

    Parameters
    ----------
    piles : pandas.DataFrame
        :data:`PILES_FILE` (``knob``, ``value``, ``alpha``, ``status`` and the measures).
    measures : sequence of str
        Those of them to summarise; if the table has none of them, every numeric column but
        :data:`BOOKKEEPING`.

    Returns
    -------
    pandas.DataFrame
        ``knob, value, alpha, measure, n, mean, sd, se, ci_lo, ci_hi``.
    """
    done = piles[piles["status"].isin(["done", "skipped"])]
    names = [name for name in measures if name in done]
    if not names:
        names = [name for name in done.select_dtypes("number") if name not in BOOKKEEPING]
    grouped = done.melt(id_vars=["knob", "value", "alpha"], value_vars=names, var_name="measure", value_name="x")
    grouped = grouped.dropna(subset=["x"]).groupby(["knob", "value", "alpha", "measure"], sort=False)["x"]
    summary = grouped.agg(n="size", mean="mean", sd="std").reset_index()
    summary["se"] = summary["sd"] / np.sqrt(summary["n"])
    half = _t_quantile(summary["n"] - 1) * summary["se"]
    summary["ci_lo"], summary["ci_hi"] = summary["mean"] - half, summary["mean"] + half
    return summary


def effects(summary):
    """Each knob value's effect on each measure at each alpha: its mean less the baseline's.

    effect = mean - mean_baseline, se = sqrt(se^2 + se_baseline^2) (the piles of the two settings
    taken as independent), 95 % interval effect +- t se with Welch's degrees of freedom, and
    ``flagged`` where |effect| > 2 se.

    Returns
    -------
    pandas.DataFrame
        ``knob, value, alpha, measure, baseline_mean, mean, effect, effect_se, ci_lo, ci_hi,
        flagged``; empty when the summary has no baseline.
    """
    baseline = summary[summary["knob"] == BASELINE][["alpha", "measure", "n", "mean", "se"]]
    varied = summary[summary["knob"] != BASELINE]
    both = varied.merge(baseline, on=["alpha", "measure"], suffixes=("", "_baseline"))
    both["effect"] = both["mean"] - both["mean_baseline"]
    both["effect_se"] = np.hypot(both["se"], both["se_baseline"])
    with np.errstate(invalid="ignore", divide="ignore"):
        dof = both["effect_se"] ** 4 / (both["se"] ** 4 / (both["n"] - 1) + both["se_baseline"] ** 4 / (both["n_baseline"] - 1))
    half = _t_quantile(dof) * both["effect_se"]
    both["ci_lo"], both["ci_hi"] = both["effect"] - half, both["effect"] + half
    both["flagged"] = (both["effect"].abs() > FLAG_SIGMA * both["effect_se"]).to_numpy()
    both = both.rename(columns={"mean_baseline": "baseline_mean"})
    return both[["knob", "value", "alpha", "measure", "baseline_mean", "mean", "effect", "effect_se", "ci_lo", "ci_hi",
                 "flagged"]]


def _t_quantile(dof):
    """The two-sided :data:`CONFIDENCE` quantile of Student's t (NaN where dof < 1 or unknown)."""
    dof = np.asarray(dof, dtype=float)
    with np.errstate(invalid="ignore"):
        return np.where(dof >= 1, stats.t.ppf(0.5 + 0.5 * CONFIDENCE, np.where(dof >= 1, dof, 1)), np.nan)


def _setting_records(planned, rows, out_dir):
    """Per-pile entries of ``study.json``: those of a sweep, each with its setting."""
    records = task_records([task for _, task in planned], rows, out_dir)
    return [{"setting": setting.name, **record} for (setting, _), record in zip(planned, records)]
