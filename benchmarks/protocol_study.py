"""The sensitivity study of issue 16: which of the paper's claims survive how a pile is made.

One protocol knob at a time around a preset, over aspect ratios, 10 piles a cell, on the
machinery of ``rodsim study`` (:func:`rodsim.study.run_study`: the sweep's Dask tasks, resumable
by each pile's ``done.json``). Four studies share one root seed (pile ``i`` of aspect ratio
``alpha`` has the same seed in all of them) and one local Dask cluster, one after the other (each
study sends its longest piles first, so a core waits at the end of a study for a short pile at
most):

* ``project``: around the project preset, at alpha 1, 2, 5, 10, 12, 20, 50, 100, 1000 (12 is
  added for the paper's alpha-12 numbers): pour cover and density (``pour_cover`` 0.33,
  ``pour_rods_per_l2`` 8), group size (``group_rods_per_l`` 20: four times larger), which rods
  move (``mobile`` all, ``mobile_depth_l`` 2), the energy window (``window`` 5000, the paper's
  fixed window; ``energy_tol`` 1e-4), the rotation size (``max_turn_deg`` 20), the floor
  (``sticky``), initial angles (``aligned``) and the ``experiment`` preset (``protocol``).
  Not here: the paper's lattice (``lattice_d`` 1) costs 27 times the baseline at alpha 100 (55 s
  of CPU a pile) and is refused below alpha 6, so it is varied around ``paper``; the funnel
  pour costs 10 times (heaps need twice the rods to be 7 L high at the walls), so it has its
  own study at the aspect ratios of the repose claim.
* ``paper``: around the paper preset, its lattice and stop rule (``lattice_stop`` drop,
  ``lattice_d`` 0), at alpha 10, 20, 50 only: the preset refuses alpha < 6 (its 1 D
  lattice is coarser than the L/6 step), and costs 7 (alpha 10) to 30 (alpha 100) times
  ``project``'s CPU a rod (every rod moves and a lattice move takes no fast path: 6.7 s a pile
  at alpha 20, 16 s at alpha 50 in a box 4 L wide, 31-72 s at alpha 100 in a box 3 L wide), so
  alpha 100 and 1000 are left out and the box is 4 L wide at alpha 50. Its baseline against
  ``project``'s is the ``protocol=paper`` effect.
* ``heap``: the project preset poured through a funnel 2 L wide (``pour_zone`` funnel) at alpha
  2, 5, 10, 12, 20, with the mobile rule for heaps (``mobile`` column) and the ``sticky`` floor;
  its baseline against ``project``'s is the ``pour_zone=funnel`` effect.
* ``rigid``: the frictional rigid-body engine (``engine`` rigid, :mod:`rodsim.rigid`), friction
  0 / 0.5 (its default, the baseline) / 1, at alpha 2, 5 and 12 only, in boxes 5 L wide: the
  engine costs 0.3 (alpha 2) to 8.7 s (alpha 20) of CPU a pile at friction 0.5, and friction 0
  costs 14 times that at alpha 12 (50 s a pile: frictionless rods slide a long time before they
  rest), so the whole engine's study at alpha 1-20 alone would take 2500 s of CPU. Its time step
  is fixed in units of sqrt(D/g), so long rods cost more still (over 75 s a pile at alpha 50).
  Its baseline against ``project``'s is the ``engine=rigid`` effect (other boxes: 5 L, not 10).

Pile sizes, and why: the default box (10 L wide, piles 7 L high) holds about 70 N L^2 rods, so
rod counts grow from 100 at alpha 1 to 1450 at alpha 1000, and alpha 1000 alone cost two thirds
of a project pile set (9.6 of 13 s of CPU). To fit the issue's target (the full study in 30
minutes on 2 cores: 3600 CPU s) the box is narrowed where rods are many or slow, keeping the
height of 7 L (the bulk window is 1 L inside walls, floor and surface, so a 4 L box keeps a
2 x 5 L bulk; the stopping-rule benchmark found bulk measures flat in height from 5 L):
``project`` 4 L at alpha 1000 (540 rods instead of 1450); ``paper`` 4 L at alpha 50; ``rigid``
5 L. A smaller box is a stronger wall effect; every cell of one aspect ratio has the same box in
every setting of a study, so a study's effects are not confounded by it (the cross-study
effects are where the boxes differ, marked below).

The extrapolation: ``--estimate`` (one pile of each study's baseline at every alpha and of each
setting at one alpha, CPU time) gave about 3260 s of CPU; a trial of the whole plan with one
pile a cell (``--piles 1``, on the shared machine at load 10-14) took 417 s of CPU and 783 s
wall, 27 % of it the paper preset at alpha 100 (72 s of CPU a pile, not the 31 s of the estimate's
seed), which was then left out: about 3000 s of CPU for 10 piles, 25 minutes on 2 cores.

Verdicts: a setting reproduces a claim (``yes``) when its mean over the piles lies within the
paper's value +- a tolerance: the paper's own error where it gives one (phi 0.68 +- 0.03, beta
2.37 +- 0.05), else the figure's reading (Q and Q~_inf +- 0.05, `<c>` +- 0.2, N L^2 "about 15"
+- 2); the angle of repose (">= 90 degrees") when the mean is 85 degrees or more. ``within CI``:
only the 95 % interval (Student t over the piles) meets that band. Friction "makes rods more
vertical" where raising it lowers Q (or lowering it raises Q) by more than 2 standard errors and
no change goes the other way. Effects are each setting's mean less its study's baseline at the
same alpha, with the Welch 95 % interval; ``*`` flags |effect| > 2 SE; ``(other box)`` marks a
cross-study effect whose two piles had different boxes.

Run (prints the wall and CPU time, then one table per claim, and writes ``OUT/claims.md`` and
the tidy ``OUT/piles.csv``, ``OUT/summary.csv``, ``OUT/effects.csv`` of all four studies)::

    /work/venv/bin/python benchmarks/protocol_study.py --out /tmp/protocol_study --jobs 2
    /work/venv/bin/python benchmarks/protocol_study.py --estimate      # time one pile a cell kind, extrapolate
    /work/venv/bin/python benchmarks/protocol_study.py --out DIR --tables-only   # tables of a study run before

Run again with the same ``--out`` to resume: piles done are kept; the times printed are those of
this run.
"""

import argparse
import resource
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from rodsim.study import (
    BASELINE, EFFECTS_FILE, PILES_FILE, STUDY_FILE, SUMMARY_FILE, effects, plan_study, run_study, summarise,
)
from rodsim.sweep import DEFAULT_MEASURE, MEASURES_DIR, finished_row, pile_builder, pile_dir_name, write_csv
from rodsim.tasks import resolve_function

ALPHAS = (1, 2, 5, 10, 12, 20, 50, 100, 1000)
PILES = 10
ROOT_SEED = 16
TARGET_CPU_S = 2 * 30 * 60
"""The issue's target, the full study in 30 minutes on 2 cores, in CPU seconds."""


@dataclass(frozen=True)
class Plan:
    """One study of the benchmark: the arguments of :func:`rodsim.study.run_study`."""

    name: str
    preset: str
    knobs: dict
    alphas: tuple
    base_options: dict = field(default_factory=dict)
    alpha_options: dict = field(default_factory=dict)
    reference_alpha: float = 10
    """The aspect ratio at which --estimate times every setting."""


def _box_l(widths_l):
    """``alpha_options`` of boxes ``widths_l[alpha]`` L wide (width_d in D)."""
    return {alpha: {"width_d": float(width_l * alpha)} for alpha, width_l in widths_l.items()}


PLANS = (
    Plan("project", "project", {
        "pour_cover": [0.33], "pour_rods_per_l2": [8.0], "group_rods_per_l": [20.0],
        "mobile": ["all"], "mobile_depth_l": [2.0], "window": [5000], "energy_tol": [1e-4],
        "max_turn_deg": [20.0], "floor": ["sticky"], "initial_angles": ["aligned"], "protocol": ["experiment"],
    }, ALPHAS, alpha_options=_box_l({1000: 4}), reference_alpha=100),
    Plan("heap", "project", {"mobile": ["column"], "floor": ["sticky"]}, (2, 5, 10, 12, 20),
         base_options={"pour_zone": "funnel"}, reference_alpha=10),
    Plan("paper", "paper", {"lattice_stop": ["drop"], "lattice_d": [0.0]}, (10, 20, 50),
         alpha_options=_box_l({50: 4}), reference_alpha=20),
    Plan("rigid", "project", {"friction": [0.0, 1.0]}, (2, 5, 12),
         base_options={"engine": "rigid"}, alpha_options=_box_l({2: 5, 5: 5, 12: 5}),
         reference_alpha=12),
)
CROSS = {"paper": ("protocol", "paper"), "heap": ("pour_zone", "funnel"), "rigid": ("engine", "rigid")}
"""Each study whose baseline is compared with ``project``'s at the same alpha, as this knob value."""


@dataclass(frozen=True)
class Claim:
    """One claim of the paper: a measure, the aspect ratios it is about, the value and its tolerance."""

    title: str
    measure: str
    alphas: tuple
    value: float
    tol: float
    one_sided: bool = False  # "value or more"
    note: str = ""


CLAIMS = (
    Claim("Q -> 0.3 at large alpha", "Q", (50, 100, 1000), 0.3, 0.05),
    Claim("`<c>` -> 3.2 by alpha 50 (gap 0.05 D)", "contact_number", (50, 100, 1000), 3.2, 0.2),
    Claim("N L^2 about 15, above the random-contact value 10", "number_density_L2", (50, 100, 1000), 15.0, 2.0,
          note="beside it `N L^2 / (pi `<c>`)`: the random-contact model with the measured `<c>` gives pi `<c>` "
               "(10 at `<c>` = 3.2); the paper's reading is about 1.5"),
    Claim("Q~_inf = 0.53 (simulation)", "Q_inf", (10, 12, 20), 0.53, 0.05,
          note="beside it Q^2 + S^2 (Q2_plus_S2, Q~_inf without bins): Q~_inf >= Q^2, so 0.53 needs Q >= 0.73"),
    Claim("void exponent beta = 2.37 +- 0.05 (alpha 20)", "void_exponent", (20,), 2.37, 0.05),
    Claim("phi = 0.68 +- 0.03 at alpha 12 (the experiment)", "packing_fraction", (12,), 0.68, 0.03),
    Claim("angle of repose 90 degrees or more at alpha 10", "repose_deg", (10,), 90.0, 5.0, one_sided=True,
          note="only a heap has a repose angle: the `pour_zone=funnel` rows; a flat pile's flanks give a few degrees"),
)
FRICTION_MEASURE = "Q"
CONTACT_CURVES = ((1.0, 4.5, "`<c>` -> 4.5 as alpha -> 1 (discs, alpha 1)"),
                  (50.0, 3.2, "`<c>` -> 3.2 by alpha 50"))
"""(alpha, the paper's `<c>`, title): tables of `<c>` against the touching gap, and the gap that gives it."""


def run_all(out_dir, piles, jobs, plans=PLANS, progress=True):
    """Run every study of ``plans`` under ``out_dir`` on one cluster of ``jobs`` workers.

    Returns
    -------
    (float, float, dict)
        Wall seconds, CPU seconds (this process and every worker), and the piles.csv table of
        each study by name.
    """
    start_wall, start_cpu = time.perf_counter(), _own_cpu_s()
    cluster = client = None
    scheduler = None
    if jobs > 1:
        from distributed import Client, LocalCluster

        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
        scheduler = cluster.scheduler_address

    def one(plan):
        table = run_study(out_dir / plan.name, plan.knobs, plan.alphas, piles, ROOT_SEED, preset=plan.preset,
                          base_options=plan.base_options, alpha_options=plan.alpha_options, jobs=1,
                          scheduler=scheduler, progress=progress)
        counts = table["status"].value_counts()
        print(f"{plan.name}: {len(table)} piles ({', '.join(f'{n} {k}' for k, n in counts.items())}), "
              f"{time.perf_counter() - start_wall:.0f} s since the start", flush=True)
        return plan.name, table

    try:
        tables = dict(map(one, plans))
        worker_cpu_s = sum(client.run(_own_cpu_s).values()) if client is not None else 0.0
    finally:
        if client is not None:
            client.close()
            cluster.close()
    return time.perf_counter() - start_wall, _own_cpu_s() - start_cpu + worker_cpu_s, tables


def _own_cpu_s():
    """User and system CPU seconds of this process so far."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def estimate(plans=PLANS, piles=PILES):
    """Time one pile of each study's baseline at every alpha and of each setting at its reference
    alpha (in this process, CPU time); print the extrapolated CPU of the full study."""
    measure = resolve_function(DEFAULT_MEASURE, "--measure")
    total = 0.0
    print("| study | setting | alpha | rods | CPU s (build + measure) |\n|---|---|---|---|---|")

    def timed(plan, alpha, knob=None, value=None):
        options = {**({} if plan.preset == "project" else {"protocol": plan.preset}), **plan.base_options,
                   **plan.alpha_options.get(alpha, {}), **({knob: value} if knob else {})}
        build, options = pile_builder(options)
        start = time.process_time()
        try:
            pile = build(float(alpha), 1, **options)
        except Exception as exc:  # a cell the preset refuses costs nothing
            print(f"| {plan.name} | {knob or BASELINE}={value} | {alpha:g} | refused | {type(exc).__name__} |")
            return 0.0
        measure(pile.table, pile.meta)
        cpu_s = time.process_time() - start
        print(f"| {plan.name} | {knob or BASELINE}={value if knob else plan.preset} | {alpha:g} | {len(pile.table)} "
              f"| {cpu_s:.2f} |", flush=True)
        return cpu_s

    for plan in plans:
        base = {alpha: timed(plan, alpha) for alpha in plan.alphas}
        ratio_sum = 1.0
        for knob, values in plan.knobs.items():
            for value in values:
                ratio_sum += timed(plan, plan.reference_alpha, knob, value) / max(base[plan.reference_alpha], 1e-3)
        study_s = piles * sum(base.values()) * ratio_sum
        total += study_s
        print(f"| {plan.name} | all {1 + sum(map(len, plan.knobs.values()))} settings x {piles} piles | "
              f"{','.join(f'{a:g}' for a in plan.alphas)} | | about {study_s:.0f} (estimate) |")
    print(f"\nestimated CPU of the full study: {total:.0f} s; on 2 cores {total / 2 / 60:.1f} min "
          f"(target {TARGET_CPU_S / 2 / 60:.0f} min)")


def done_piles(out_dir, plan, piles=PILES):
    """The rows of the study's piles done so far (of the first ``piles`` of each cell), from their
    ``done.json`` markers, as in its ``piles.csv``; None when there are none. Read so, a study
    still running, stopped, or run with fewer piles a cell is summarised on what it has."""
    folder = out_dir / plan.name
    if not (folder / STUDY_FILE).is_file():
        return None
    rows = []
    for setting, task in plan_study(folder, plan.preset, plan.knobs, plan.alphas, piles, ROOT_SEED,
                                    plan.base_options, alpha_options=plan.alpha_options):
        row = finished_row(task)
        if row is not None:
            rows.append({"setting": setting.name, "knob": setting.knob, "value": str(setting.value), **row,
                         "status": "done"})
    return pd.DataFrame(rows) if rows else None


def load(out_dir, plans=PLANS):
    """The piles of every study (a ``study`` column first) and their summary and effects.

    The effects hold, besides each study's own, each other study's baseline against ``project``'s
    at the same alpha (``protocol=paper``, ``engine=rigid``).
    """
    piles, summaries, effect_tables = [], [], []
    for plan in plans:
        table = done_piles(out_dir, plan)
        if table is None:
            continue
        piles.append(table.assign(study=plan.name))
        summary = summarise(table)
        summaries.append(summary.assign(study=plan.name))
        effect_tables.append(effects(summary).assign(study=plan.name))
    summary = pd.concat(summaries, ignore_index=True)
    project = summary[(summary["study"] == "project") & (summary["knob"] == BASELINE)]
    boxes = {plan.name: plan for plan in plans}
    for name, (knob, value) in CROSS.items():
        other = summary[(summary["study"] == name) & (summary["knob"] == BASELINE)].assign(knob=knob, value=value)
        if len(project) and len(other) and "project" in boxes:
            cross = effects(pd.concat([project, other])).assign(study="project")
            cross["box_differs"] = [_geometry(boxes["project"], alpha) != _geometry(boxes[name], alpha)
                                    for alpha in cross["alpha"]]
            effect_tables.append(cross)
    order = lambda frame: frame[["study", *[c for c in frame.columns if c != "study"]]]  # noqa: E731
    return (order(pd.concat(piles, ignore_index=True)), order(summary),
            order(pd.concat(effect_tables, ignore_index=True)))


BASELINE_NAMES = {"heap": "pour_zone=funnel", "rigid": "engine=rigid, friction=0.5"}
"""How a study's baseline is named where its preset's name would not say it (the rigid engine's default)."""


def _geometry(plan, alpha):
    """The box and size options of ``plan``'s piles at ``alpha``."""
    options = {**plan.base_options, **plan.alpha_options.get(alpha, {})}
    return {key: options.get(key) for key in ("width_d", "height_d", "n_rods")}


def _label(study, knob, value):
    """``study: KNOB=VALUE``, or ``study: PRESET (baseline)``."""
    return f"{study}: " + (f"{BASELINE_NAMES.get(study, value)} (baseline)" if knob == BASELINE else f"{knob}={value}")


def _interval(mean, lo, hi, digits=2):
    """``mean [lo, hi]``; ``n/a`` without a mean, ``(1 pile)`` without an interval."""
    if not np.isfinite(mean):
        return "n/a"
    if not np.isfinite(lo):
        return f"{mean:.{digits}f} (1 pile)"
    return f"{mean:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _verdict(claim, row):
    """``yes`` when the row's mean lies within the claim's value +- its tolerance, ``within CI``
    when only its 95 % interval meets that band, else ``no`` (``n/a`` without a mean)."""
    if not np.isfinite(row.mean):
        return "n/a"
    lo, hi = (row.ci_lo, row.ci_hi) if np.isfinite(row.ci_lo) else (row.mean, row.mean)
    low_end = claim.value - claim.tol
    high_end = np.inf if claim.one_sided else claim.value + claim.tol
    if low_end <= row.mean <= high_end:
        return "yes"
    return "within CI" if hi >= low_end and lo <= high_end else "no"


def claim_table(claim, summary, effect_table, extras=()):
    """Markdown rows of one claim: every setting at each of its alphas, value, effect, verdict.

    ``extras`` are ``(header, function(cells, key) -> text)`` columns, ``cells`` the summary
    indexed by (study, knob, value, alpha, measure) and ``key`` the row's first four.

    Returns
    -------
    (list of str, dict)
        The table's lines, and verdict -> [(setting label, alpha)].
    """
    indexed = summary.set_index(["study", "knob", "value", "alpha", "measure"])
    rows = summary[(summary["measure"] == claim.measure) & summary["alpha"].isin(claim.alphas)]
    effect_of = {(r.study, r.knob, r.value, r.alpha): r
                 for r in effect_table[effect_table["measure"] == claim.measure].itertuples()}
    headers = ["setting", "alpha", "piles", f"{claim.measure} [95 % CI]", "effect vs baseline [95 % CI]",
               *[header for header, _ in extras], "reproduces"]
    lines = ["| " + " | ".join(headers) + " |", "|---" * len(headers) + "|"]
    verdicts = {}
    for row in rows.itertuples():
        key = (row.study, row.knob, row.value, row.alpha)
        effect = effect_of.get(key)
        against = ""
        if row.knob == BASELINE and row.study in CROSS:  # another study's baseline: its effect against project's
            effect, against = effect_of.get(("project", *CROSS[row.study], row.alpha)), "vs project: "
        effect_text = "" if effect is None else against + (
            _interval(effect.effect, effect.ci_lo, effect.ci_hi) + (" *" if effect.flagged else "")
            + (" (other box)" if getattr(effect, "box_differs", False) is True else ""))
        verdict = _verdict(claim, row)
        label = _label(row.study, row.knob, row.value)
        verdicts.setdefault(verdict, []).append((label, row.alpha))
        cells = [label, f"{row.alpha:g}", f"{row.n}", _interval(row.mean, row.ci_lo, row.ci_hi), effect_text,
                 *[column(indexed, key) for _, column in extras], verdict]
        lines.append("| " + " | ".join(cells) + " |")
    return lines, verdicts


def _measure_column(measure):
    """An ``extras`` column: another measure's mean [95 % CI] in the same cell."""
    def column(cells, key):
        if (*key, measure) not in cells.index:
            return ""
        cell = cells.loc[(*key, measure)]
        return _interval(cell["mean"], cell["ci_lo"], cell["ci_hi"])
    return column


def _rcm_ratio(cells, key):
    """An ``extras`` column: N L^2 / (pi `<c>`), the density over the random-contact model's."""
    try:
        return f"{cells.loc[(*key, 'number_density_L2'), 'mean'] / (np.pi * cells.loc[(*key, 'contact_number'), 'mean']):.2f}"
    except KeyError:
        return ""


EXTRAS = {
    "number_density_L2": (("`<c>`", _measure_column("contact_number")), ("N L^2 / (pi `<c>`)", _rcm_ratio)),
    "Q_inf": (("Q^2 + S^2", _measure_column("Q2_plus_S2")), ("Q", _measure_column("Q"))),
    "packing_fraction": (("`<c>`", _measure_column("contact_number")),),
}


def contact_gap_table(out_dir, piles, alpha, target):
    """`<c>` of the bulk against the touching gap at ``alpha``, per setting (mean +- 95 % half-width
    over the piles, from each pile's ``contacts_vs_gap.csv``), and the gap at which the mean
    reaches ``target``."""
    from scipy import stats

    done = piles[(piles["alpha"] == alpha) & piles["status"].isin(["done", "skipped"])]
    rows = []
    for (study, setting, knob, value), group in done.groupby(["study", "setting", "knob", "value"], sort=False):
        curves = [pd.read_csv(out_dir / study / setting / pile_dir_name(alpha, int(p)) / MEASURES_DIR /
                              "contacts_vs_gap.csv") for p in group["pile"]]
        by_gap = pd.concat(curves).groupby("gap_d")["contact_number"]
        mean, sd, n = by_gap.mean(), by_gap.std(), by_gap.count()
        half = stats.t.ppf(0.975, np.maximum(n - 1, 1)) * sd / np.sqrt(n)
        reach = np.interp(target, mean.to_numpy(), mean.index.to_numpy(), left=np.nan, right=np.nan)
        rows.append((_label(study, knob, value), mean, half, reach))
    if not rows:
        return []
    gaps = rows[0][1].index
    lines = ["| setting | " + " | ".join(f"`<c>` at {g:g} D" for g in gaps) + f" | gap where `<c>` = {target:g} |",
             "|---" * (len(gaps) + 2) + "|"]
    for label, mean, half, reach in rows:
        lines.append(f"| {label} | " + " | ".join(f"{m:.2f} +- {h:.2f}" for m, h in zip(mean, half))
                     + f" | {_gap_text(reach, target, mean)} |")
    return lines


def _gap_text(reach, target, mean):
    """The gap at which the mean `<c>` reaches ``target``, or on which side of the gaps it lies."""
    if np.isfinite(reach):
        return f"{reach:.2f} D"
    if not np.isfinite(mean.to_numpy()).any():
        return "n/a"
    return f"< {mean.index[0]:g} D" if target < mean.iloc[0] else f"> {mean.index[-1]:g} D"


def friction_lines(effect_table):
    """The friction claim: the effect of friction 0 and 1 against 0.5 on Q at every alpha."""
    rows = effect_table[(effect_table["study"] == "rigid") & (effect_table["knob"] == "friction")
                        & (effect_table["measure"] == FRICTION_MEASURE)]
    lines = ["| alpha | Q at friction 0.5 | effect of friction 0 [95 % CI] | effect of friction 1 [95 % CI] |"
             " more vertical with friction |", "|---|---|---|---|---|"]
    verdicts = {}
    for alpha, group in rows.groupby("alpha"):
        by_value = {float(r.value): r for r in group.itertuples()}
        low, high = by_value.get(0.0), by_value.get(1.0)
        cells = [_interval(r.effect, r.ci_lo, r.ci_hi) + (" *" if r.flagged else "") if r is not None else "n/a"
                 for r in (low, high)]
        steeper = any(r is not None and r.flagged and sign * r.effect > 0 for r, sign in ((low, 1), (high, -1)))
        flatter = any(r is not None and r.flagged and sign * r.effect < 0 for r, sign in ((low, 1), (high, -1)))
        verdict = "yes" if steeper and not flatter else ("no (flatter)" if flatter else "no (within 2 SE)")
        verdicts.setdefault("yes" if verdict == "yes" else "no", []).append(("rigid: friction 0 / 0.5 / 1", alpha))
        lines.append(f"| {alpha:g} | {group.iloc[0].baseline_mean:.2f} | {cells[0]} | {cells[1]} | {verdict} |")
    return lines, verdicts


def report(out_dir, plans=PLANS):
    """Write the tidy tables of all studies and ``claims.md``; return the markdown."""
    piles, summary, effect_table = load(out_dir, plans)
    write_csv(piles, out_dir / PILES_FILE)
    write_csv(summary, out_dir / SUMMARY_FILE)
    write_csv(effect_table, out_dir / EFFECTS_FILE)
    refused = piles[piles["status"] == "failed"]
    text, overview = [], ["| claim | reproduced by (mean within the tolerance) | within the 95 % CI only | not reproduced by |",
                          "|---|---|---|---|"]
    for claim in CLAIMS:
        lines, verdicts = claim_table(claim, summary, effect_table, EXTRAS.get(claim.measure, ()))
        text += [f"### {claim.title}", "", *([claim.note, ""] if claim.note else []), *lines, ""]
        overview.append(_overview_row(claim.title, verdicts))
    for alpha, value, title in CONTACT_CURVES:
        text += [f"### {title}: `<c>` of the bulk against the touching gap", "",
                 *contact_gap_table(out_dir, piles, alpha, value), ""]
    lines, verdicts = friction_lines(effect_table)
    text += ["### friction makes rods more vertical (rigid engine; Q falls as friction rises)", "", *lines, ""]
    overview.append(_overview_row("friction makes rods more vertical", verdicts))
    if len(refused):
        reasons = refused.groupby(["study", "setting"])["alpha"].apply(lambda a: ", ".join(f"{x:g}" for x in a.unique()))
        text += ["Piles not built (refused by the builder): " + "; ".join(
            f"{study}: {setting} at alpha {alphas}" for (study, setting), alphas in reasons.items()) + ".", ""]
    markdown = "\n".join(["## Which claims reproduce", "", *overview, "", *text])
    (out_dir / "claims.md").write_text(markdown + "\n")
    return markdown


def _overview_row(title, verdicts):
    """A row of the overview: the settings (with their alphas) of each verdict."""
    def names(verdict, baselines_only=False):
        alphas = {}
        for label, alpha in verdicts.get(verdict, []):
            if not baselines_only or label.endswith("(baseline)"):
                alphas.setdefault(label, []).append(f"{alpha:g}")
        return "; ".join(f"{label} ({', '.join(found)})" for label, found in alphas.items()) or "none"
    count = len(verdicts.get("no", []))
    others = f"{count} cells (per-claim table below), the baselines among them: {names('no', True)}" if count else "none"
    return f"| {title} | {names('yes')} | {names('within CI')} | {others} |"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("protocol_study"), help="study folder (reused to resume)")
    parser.add_argument("--piles", type=int, default=PILES, help=f"piles a cell (default {PILES})")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    parser.add_argument("--only", nargs="+", choices=[plan.name for plan in PLANS], help="run these studies only")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar of piles")
    parser.add_argument("--estimate", action="store_true", help="time one pile a cell kind and extrapolate")
    parser.add_argument("--tables-only", action="store_true", help="build nothing: the tables of the study in --out")
    args = parser.parse_args()
    plans = [plan for plan in PLANS if not args.only or plan.name in args.only]
    if args.estimate:
        estimate(plans, args.piles)
        return
    args.out.mkdir(parents=True, exist_ok=True)
    if not args.tables_only:
        wall_s, cpu_s, tables = run_all(args.out, args.piles, args.jobs, plans, progress=not args.no_progress)
        built = sum(int((table["status"] == "done").sum()) for table in tables.values())
        print(f"wall {wall_s:.0f} s ({wall_s / 60:.1f} min) for {built} piles built now on {args.jobs} workers; "
              f"CPU {cpu_s:.0f} s (this process and every worker), {cpu_s / 2 / 60:.1f} min on 2 cores "
              f"(target 30 min); the machine is shared, so the wall time is an upper bound")
    print(report(args.out, plans))


if __name__ == "__main__":
    main()
