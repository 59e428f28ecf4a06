"""Aspect-ratio sweeps: many simulated piles, each built and measured as an independent task.

A sweep folder holds one subfolder per pile and two files for the whole sweep::

    sweep/
      sweep.json                root seed, parameters, per-pile status, package version
      summary.csv               one row per pile: alpha, pile, seed, status, times, pile measures
      alpha_0010/pile_00/
        pile.csv, pile.json     the rod table and its parameters (rodsim.pile.write_pile)
        measures/               what the measuring step writes
        done.json               written last: the pile's row of summary.csv

The measuring step is named, not imported: ``measure`` is a ``"module:function"`` resolved with
:mod:`importlib` in the worker (default :data:`DEFAULT_MEASURE`), called as
``function(table, meta)`` and returning an object with ``scalars`` (a dict, the row's measures)
and ``write(folder)``. The simulator thus names no package of the measures in an import.

A pile whose ``done.json`` matches its task (same alpha, index, seed and pile options) is complete
and is not rebuilt, so a killed sweep run again picks up where it stopped. Seeds come from one root
seed through :class:`numpy.random.SeedSequence`, keyed by the aspect ratio and the pile index, so
pile ``i`` of aspect ratio ``alpha`` is the same whatever the worker count, the order in which
tasks run or the other aspect ratios in the sweep.
"""

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from rodsim.errors import InputError
from rodsim.files import atomic_output, read_json, write_json
from rodsim.tasks import failure_reason, map_tasks, resolve_function

SWEEP_FILE = "sweep.json"
SUMMARY_FILE = "summary.csv"
DONE_FILE = "done.json"
PILE_FILE = "pile.csv"
MEASURES_DIR = "measures"
DEFAULT_MEASURE = "rodvision.measures:measure_simulated"
"""The measuring step of a sweep unless another is named: ``measure_pile`` with the pile's cell."""


@dataclass(frozen=True)
class PileTask:
    """One pile of a sweep: what to build and where to put it.

    Attributes
    ----------
    alpha : float
        Aspect ratio L / D.
    index : int
        Pile number within its aspect ratio (0, 1, ...).
    seed : int
        The pile's seed (32-bit), spawned from the sweep's root seed.
    pile_dir : str
        Folder of the pile's files.
    pile_options : dict
        Keyword arguments of :func:`rodsim.pile.build_pile` other than alpha and seed.
    measure : str
        The measuring step, ``"module:function"`` (see the module docstring).
    """

    alpha: float
    index: int
    seed: int
    pile_dir: str
    pile_options: dict = field(default_factory=dict)
    measure: str = DEFAULT_MEASURE

    def identity(self):
        """The fields a finished pile's marker must match for the pile to count as done."""
        return {"alpha": self.alpha, "pile": self.index, "seed": self.seed, "pile_options": self.pile_options}


def pile_seed(root_seed, alpha, index):
    """The seed of pile ``index`` of aspect ratio ``alpha``, spawned from ``root_seed``.

    The child :class:`numpy.random.SeedSequence` has spawn key (alpha in thousandths, index), so
    it does not depend on which other piles the sweep holds or in which order they run.

    Returns
    -------
    int
        A seed in [0, 2**32).
    """
    child = np.random.SeedSequence(root_seed, spawn_key=(int(round(alpha * 1000)), index))
    return int(child.generate_state(1, dtype=np.uint32)[0])


def pile_dir_name(alpha, index):
    """Relative folder of a pile: ``alpha_0012/pile_03`` (``alpha_0012.5/...`` if not whole)."""
    return f"alpha_{alpha:04g}/pile_{index:02d}"


def plan_sweep(out_dir, alphas, piles, root_seed, pile_options=None, measure=DEFAULT_MEASURE):
    """List the tasks of a sweep, aspect ratio by aspect ratio.

    Parameters
    ----------
    out_dir : str or Path
        The sweep folder.
    alphas : sequence of float
        Aspect ratios L / D, each at least 1, no repeats.
    piles : int
        Piles per aspect ratio, at least 1.
    root_seed : int
        Non-negative root seed.
    pile_options : dict, optional
        Passed to :func:`rodsim.pile.build_pile` for every pile.
    measure : str
        The measuring step of every pile, ``"module:function"``.

    Returns
    -------
    list of PileTask
    """
    alphas = [float(alpha) for alpha in alphas]
    if not alphas:
        raise InputError("--alpha: give at least one aspect ratio")
    if any(not np.isfinite(alpha) or alpha < 1 for alpha in alphas):
        raise InputError(f"--alpha: aspect ratios must be finite and at least 1, got {alphas}")
    if len(set(alphas)) != len(alphas):
        raise InputError(f"--alpha: repeated aspect ratio in {alphas}")
    if isinstance(piles, bool) or not isinstance(piles, int) or piles < 1:
        raise InputError(f"--piles: must be a positive integer, got {piles!r}")
    if isinstance(root_seed, bool) or not isinstance(root_seed, int) or root_seed < 0:
        raise InputError(f"--seed: must be a non-negative integer, got {root_seed!r}")
    out_dir = Path(out_dir)
    return [
        PileTask(alpha, index, pile_seed(root_seed, alpha, index), str(out_dir / pile_dir_name(alpha, index)),
                 dict(pile_options or {}), measure)
        for alpha in alphas
        for index in range(piles)
    ]


def finished_row(task):
    """The summary row of a pile already complete on disk, or None if it must be (re)built."""
    marker = Path(task.pile_dir) / DONE_FILE
    if not marker.is_file():
        return None
    try:
        done = read_json(marker)
    except InputError:
        return None
    if done.get("task") != task.identity():
        return None
    return done["row"]


ENGINES = {"monte-carlo": "rodsim.pile:build_pile", "rigid": "rodsim.rigid:build_rigid_pile"}
"""The pile builders by engine name (``engine`` among a sweep's pile options; default monte-carlo)."""


def pile_builder(options):
    """The builder of the engine that ``options`` name, and the options it takes (``engine`` removed)."""
    options = dict(options)
    engine = options.pop("engine", "monte-carlo")
    if engine not in ENGINES:
        raise InputError(f"engine: expected one of {', '.join(ENGINES)}, got {engine!r}")
    return resolve_function(ENGINES[engine], "engine"), options


def builder_keywords(options):
    """The keywords (besides alpha, seed and progress) that the builder of ``options``' engine
    takes: its named parameters, and for the Monte Carlo its protocol knobs."""
    import inspect

    from rodsim.protocol import KNOBS

    builder, _ = pile_builder(options)
    named = {name for name, p in inspect.signature(builder).parameters.items()
             if p.kind is not inspect.Parameter.VAR_KEYWORD}
    knobs = set(KNOBS) if any(p.kind is inspect.Parameter.VAR_KEYWORD
                              for p in inspect.signature(builder).parameters.values()) else set()
    return (named | knobs | {"engine"}) - {"alpha", "seed", "progress"}


def build_and_measure(task):
    """Build one pile, write it and its measures, then its ``done.json`` marker, and return its row.

    This is the task that a sweep sends to the workers; it imports the simulator and resolves the
    measuring step itself so that a worker process needs nothing but the task.

    Returns
    -------
    dict
        ``alpha, pile, seed, status, build_time_s, measure_time_s`` and the pile's scalar
        measures (``scalars`` of what the measuring step returns).
    """
    from rodsim.pile import write_pile

    measure = resolve_function(task.measure, "--measure")
    build_pile, pile_options = pile_builder(task.pile_options)
    pile_dir = Path(task.pile_dir)
    (pile_dir / DONE_FILE).unlink(missing_ok=True)
    start_s = time.perf_counter()
    pile = build_pile(task.alpha, task.seed, **pile_options)
    build_time_s = time.perf_counter() - start_s
    write_pile(pile, pile_dir / PILE_FILE)
    start_s = time.perf_counter()
    measures = measure(pile.table, pile.meta)
    measure_time_s = time.perf_counter() - start_s
    measures.write(pile_dir / MEASURES_DIR)
    row = {
        "alpha": task.alpha,
        "pile": task.index,
        "seed": task.seed,
        "status": "done",
        "build_time_s": build_time_s,
        "measure_time_s": measure_time_s,
        **measures.scalars,
    }
    write_json(pile_dir / DONE_FILE, {"task": task.identity(), "row": row})
    return row


def run_pile_tasks(tasks, *, jobs=1, scheduler=None, progress=True, before=None):
    """Build and measure every task whose pile is not already done; the rows of all of them.

    Parameters
    ----------
    tasks : list of PileTask
        Each with its own ``pile_dir``.
    jobs, scheduler, progress :
        As in :func:`rodsim.tasks.map_tasks`.
    before : callable, optional
        Called with the rows of the piles done before (by ``pile_dir``) once they are known and
        before any pile is built (a sweep records its state then).

    Returns
    -------
    dict
        ``pile_dir`` -> row: that of :func:`build_and_measure` (status ``done``), of the
        marker (``skipped``), or ``alpha, pile, seed, status failed, error``.
    """
    rows, to_run = {}, []
    for task in tasks:
        row = finished_row(task)
        if row is None:
            to_run.append(task)
        else:
            rows[task.pile_dir] = {**row, "status": "skipped"}
    if before is not None:
        before(rows)
    # Longest first: build time grows with alpha, so the last tasks to finish are short ones.
    to_run.sort(key=lambda task: -task.alpha)
    for task, row, error in map_tasks(build_and_measure, to_run, jobs=jobs, scheduler=scheduler, desc="piles",
                                      progress=progress):
        rows[task.pile_dir] = row if error is None else {"alpha": task.alpha, "pile": task.index, "seed": task.seed,
                                                     "status": "failed", "error": failure_reason(task.pile_dir, error)}
    return rows


def summary_frame(tasks, rows):
    """The rows of the tasks, in the tasks' order, as a table with an ``error`` column ("" if none)."""
    summary = pd.DataFrame([rows[task.pile_dir] for task in tasks])
    if "error" not in summary:
        summary["error"] = ""
    summary["error"] = summary["error"].fillna("")
    return summary


def write_csv(frame, path):
    """Write a table atomically, floats to 10 significant digits."""
    with atomic_output(path) as tmp:
        frame.to_csv(tmp, index=False, float_format="%.10g")


def run_sweep(out_dir, alphas, piles=5, root_seed=None, *, pile_options=None, measure=DEFAULT_MEASURE, jobs=1,
              scheduler=None, progress=True):
    """Build and measure every pile of a sweep that is not already done, and write the summary.

    Parameters
    ----------
    out_dir : str or Path
        The sweep folder (created if needed). If it already holds a sweep, its root seed, pile
        options and measuring step are kept, and piles already done are not rebuilt.
    alphas : sequence of float
        Aspect ratios L / D.
    piles : int
        Piles per aspect ratio.
    root_seed : int, optional
        Root of all pile seeds. Default: the folder's previous root seed, else a fresh random
        one (recorded in ``sweep.json``).
    pile_options : dict, optional
        Keyword arguments passed to :func:`rodsim.pile.build_pile` for every pile.
    measure : str
        The measuring step, ``"module:function"`` (recorded in ``sweep.json``).
    jobs, scheduler :
        Where the tasks run, as in :func:`rodsim.tasks.map_tasks`.
    progress : bool
        Show a progress bar of piles done.

    Returns
    -------
    pandas.DataFrame
        The summary, one row per pile, ordered by alpha then pile; ``status`` is ``done`` (built
        now), ``skipped`` (done before) or ``failed`` (with its ``error``).

    Raises
    ------
    InputError
        Nonsense parameters, a measuring step that cannot be found, or a root seed, pile
        options or measuring step that differ from the sweep already in ``out_dir``.
    """
    from rodsim import __version__

    out_dir = Path(out_dir)
    pile_options = dict(pile_options or {})
    resolve_function(measure, "--measure")
    root_seed = kept_root_seed(out_dir / SWEEP_FILE, root_seed, pile_options=pile_options, measure=measure)
    tasks = plan_sweep(out_dir, alphas, piles, root_seed, pile_options, measure)
    parameters = {"root_seed": root_seed, "alphas": list(dict.fromkeys(task.alpha for task in tasks)),
                  "piles": piles, "pile_options": pile_options, "measure": measure, "version": __version__}
    start_s = time.perf_counter()
    rows = run_pile_tasks(tasks, jobs=jobs, scheduler=scheduler, progress=progress, before=lambda done: write_json(
        out_dir / SWEEP_FILE, {**parameters, "state": "running", "tasks": task_records(tasks, done, out_dir)}))
    summary = summary_frame(tasks, rows)
    write_csv(summary, out_dir / SUMMARY_FILE)
    write_json(out_dir / SWEEP_FILE, {**parameters, "state": "finished", "wall_time_s": time.perf_counter() - start_s,
                                      "tasks": task_records(tasks, rows, out_dir)})
    return summary


def kept_root_seed(record_file, root_seed, **fixed):
    """The root seed to use for a sweep or study, checked against the one already recorded.

    Parameters
    ----------
    record_file : Path
        ``sweep.json`` or ``study.json``; if it exists, its root seed is kept and each of
        ``fixed`` must equal what it records (a measuring step it does not record is
        :data:`DEFAULT_MEASURE`, as sweeps made before it was recorded).
    root_seed : int or None
        The root seed asked for; None: the recorded one, else a fresh random one.
    **fixed
        The parameters that must not change within one folder (pile options, measuring step).

    Raises
    ------
    InputError
        A root seed or one of ``fixed`` that differs from the record.
    """
    if record_file.is_file():
        previous = read_json(record_file)
        if root_seed is not None and root_seed != previous.get("root_seed"):
            raise InputError(f"{record_file}: this folder has root seed {previous.get('root_seed')}, not {root_seed};"
                             " choose another --out")
        for name, value in fixed.items():
            recorded = previous.get(name, DEFAULT_MEASURE if name == "measure" else {})
            if recorded != value:
                raise InputError(f"{record_file}: this folder has {name.replace('_', ' ')} {recorded}, not {value};"
                                 " choose another --out")
        return int(previous["root_seed"])
    if root_seed is None:
        return int(np.random.SeedSequence().generate_state(1, dtype=np.uint32)[0])
    return root_seed


def sweep_command(info):
    """The ``rodsim sweep`` command line that rebuilds a sweep from its ``sweep.json`` (``info``),
    ending in ``--out DIR.``; ``"unknown (no sweep.json)."`` without a root seed."""
    from rodsim.commands.pile import ENGINE_OPTIONS, PILE_OPTIONS

    if "root_seed" not in info:
        return "unknown (no sweep.json)."
    flag_of = {keyword: "--" + dest.replace("_", "-") for dest, keyword in {**PILE_OPTIONS, **ENGINE_OPTIONS}.items()}
    words = ["rodsim sweep", "--alpha", ",".join(f"{alpha:g}" for alpha in info.get("alphas", [])),
             "--piles", str(info.get("piles")), "--seed", str(info["root_seed"])]
    for keyword, value in info.get("pile_options", {}).items():
        words += [flag_of.get(keyword, keyword)] + ([] if value is True else [f"{value}"])
    if info.get("measure", DEFAULT_MEASURE) != DEFAULT_MEASURE:
        words += ["--measure", info["measure"]]
    return " ".join(words + ["--out", "DIR."])


def task_records(tasks, rows, out_dir):
    """Per-pile entries of ``sweep.json``: alpha, pile, seed, folder, status and error."""
    records = []
    for task in tasks:
        row = rows.get(task.pile_dir, {})
        records.append({"alpha": task.alpha, "pile": task.index, "seed": task.seed,
                        "dir": str(Path(task.pile_dir).relative_to(out_dir)),
                        "status": row.get("status", "pending"), "error": row.get("error")})
    return records
