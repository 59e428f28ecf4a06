"""Aspect-ratio sweeps: many simulated piles, each built and measured as an independent task.

A sweep folder holds one subfolder per pile and two files for the whole sweep::

    sweep/
      sweep.json                root seed, parameters, per-pile status, package version
      summary.csv               one row per pile: alpha, pile, seed, status, times, pile measures
      alpha_0010/pile_00/
        pile.csv, pile.json     the rod table and its parameters (rodsim.pile.write_pile)
        measures/               rodvision.measures.PileMeasures.write
        done.json               written last: the pile's row of summary.csv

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
from rodsim.tasks import failure_reason, map_tasks

SWEEP_FILE = "sweep.json"
SUMMARY_FILE = "summary.csv"
DONE_FILE = "done.json"
PILE_FILE = "pile.csv"
MEASURES_DIR = "measures"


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
    """

    alpha: float
    index: int
    seed: int
    pile_dir: str
    pile_options: dict = field(default_factory=dict)

    @property
    def key(self):
        """``(alpha, index)``: the pile's place in the sweep."""
        return self.alpha, self.index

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


def plan_sweep(out_dir, alphas, piles, root_seed, pile_options=None):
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
                 dict(pile_options or {}))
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


def build_and_measure(task):
    """Build one pile, write it and its measures, then its ``done.json`` marker, and return its row.

    This is the task that a sweep sends to the workers; it imports the simulator and the measures
    itself so that a worker process needs nothing but the task.

    Returns
    -------
    dict
        ``alpha, pile, seed, status, build_time_s, measure_time_s`` and the pile's scalar
        measures (:attr:`rodvision.measures.PileMeasures.scalars`).
    """
    from rodsim.pile import build_pile, write_pile

    pile_dir = Path(task.pile_dir)
    (pile_dir / DONE_FILE).unlink(missing_ok=True)
    start_s = time.perf_counter()
    pile = build_pile(task.alpha, task.seed, **task.pile_options)
    build_time_s = time.perf_counter() - start_s
    write_pile(pile, pile_dir / PILE_FILE)
    start_s = time.perf_counter()
    measures = measure_simulated(pile.table, pile.meta)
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


def measure_simulated(table, meta, source="pile JSON"):
    """:func:`rodvision.measures.measure_pile` of a simulated pile, with its box and rod shape.

    Parameters
    ----------
    table : pandas.DataFrame
        The pile's rod table.
    meta : dict
        Its parameters (``pile.json``): the cell by :func:`rodsim.rodtable.pile_cell`.
    source : str
        What to name if the parameters are bad (the JSON's path).

    Returns
    -------
    rodvision.measures.PileMeasures
    """
    from rodsim.rodtable import pile_cell
    from rodvision.measures import measure_pile

    box_width_d, shape = pile_cell(meta, source)
    return measure_pile(table, box_width_d=box_width_d, shape=shape)


def run_sweep(out_dir, alphas, piles=5, root_seed=None, *, pile_options=None, jobs=1, scheduler=None,
              progress=True):
    """Build and measure every pile of a sweep that is not already done, and write the summary.

    Parameters
    ----------
    out_dir : str or Path
        The sweep folder (created if needed). If it already holds a sweep, its root seed and pile
        options are kept, and piles already done are not rebuilt.
    alphas : sequence of float
        Aspect ratios L / D.
    piles : int
        Piles per aspect ratio.
    root_seed : int, optional
        Root of all pile seeds. Default: the folder's previous root seed, else a fresh random
        one (recorded in ``sweep.json``).
    pile_options : dict, optional
        Keyword arguments passed to :func:`rodsim.pile.build_pile` for every pile.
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
        Nonsense parameters, or a root seed or pile options that differ from the sweep already
        in ``out_dir``.
    """
    from rodsim import __version__

    out_dir = Path(out_dir)
    pile_options = dict(pile_options or {})
    root_seed = _root_seed(out_dir, root_seed, pile_options)
    tasks = plan_sweep(out_dir, alphas, piles, root_seed, pile_options)
    parameters = {"root_seed": root_seed, "alphas": list(dict.fromkeys(task.alpha for task in tasks)),
                  "piles": piles,
                  "pile_options": pile_options, "version": __version__}
    rows = {}
    to_run = []
    for task in tasks:
        row = finished_row(task)
        if row is None:
            to_run.append(task)
        else:
            rows[task.key] = {**row, "status": "skipped"}
    # Longest first: build time grows with alpha, so the last tasks to finish are short ones.
    to_run.sort(key=lambda task: -task.alpha)
    write_json(out_dir / SWEEP_FILE, {**parameters, "state": "running", "tasks": _task_records(tasks, rows, out_dir)})
    start_s = time.perf_counter()
    for task, row, error in map_tasks(build_and_measure, to_run, jobs=jobs, scheduler=scheduler, desc="piles",
                                      progress=progress):
        rows[task.key] = row if error is None else {"alpha": task.alpha, "pile": task.index, "seed": task.seed,
                                                "status": "failed", "error": failure_reason(task.pile_dir, error)}
    summary = pd.DataFrame([rows[task.key] for task in tasks])
    if "error" not in summary:
        summary["error"] = ""
    summary["error"] = summary["error"].fillna("")
    with atomic_output(out_dir / SUMMARY_FILE) as tmp:
        summary.to_csv(tmp, index=False, float_format="%.10g")
    write_json(out_dir / SWEEP_FILE, {**parameters, "state": "finished", "wall_time_s": time.perf_counter() - start_s,
                                      "tasks": _task_records(tasks, rows, out_dir)})
    return summary


def _root_seed(out_dir, root_seed, pile_options):
    """The root seed to use, checked against a sweep already in ``out_dir``."""
    sweep_file = out_dir / SWEEP_FILE
    if sweep_file.is_file():
        previous = read_json(sweep_file)
        if root_seed is not None and root_seed != previous.get("root_seed"):
            raise InputError(f"{sweep_file}: this sweep has root seed {previous.get('root_seed')}, not {root_seed};"
                             " choose another --out for a new sweep")
        if previous.get("pile_options", {}) != pile_options:
            raise InputError(f"{sweep_file}: this sweep has pile options {previous.get('pile_options')},"
                             f" not {pile_options}; choose another --out for a new sweep")
        return int(previous["root_seed"])
    if root_seed is None:
        return int(np.random.SeedSequence().generate_state(1, dtype=np.uint32)[0])
    return root_seed


def _task_records(tasks, rows, out_dir):
    """Per-pile entries of ``sweep.json``: alpha, pile, seed, folder, status and error."""
    records = []
    for task in tasks:
        row = rows.get(task.key, {})
        records.append({"alpha": task.alpha, "pile": task.index, "seed": task.seed,
                        "dir": str(Path(task.pile_dir).relative_to(out_dir)),
                        "status": row.get("status", "pending"), "error": row.get("error")})
    return records
