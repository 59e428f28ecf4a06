"""Read the report's two inputs and measure every pile in them with :mod:`rodvision.measures`.

- the experiment: a ``rodvision analyze`` results folder, one ``P.rods.csv`` rod table per photo;
- the simulation: a ``rodsim sweep`` folder, one ``alpha_*/pile_*/pile.csv`` per finished pile.

Both are measured by the same :func:`rodvision.measures.measure_pile`, so experiment and
simulation are compared through one implementation of every measure.
"""

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from rodsim.errors import InputError
from rodsim.files import read_json
from rodsim.tasks import map_tasks
from rodvision.report.provenance import pile_labels

EXPERIMENT_GLOB = "*.rods.csv"
PHOTO_ALPHA_TOLERANCE = 0.2  # photos whose measured aspect ratios differ by less than 20 % are one set
SIMULATION_GLOB = "alpha_*/pile_*/done.json"


@dataclass(frozen=True)
class Sample:
    """One measured pile: a photo or a simulated pile.

    Attributes
    ----------
    name : str
        The photo's stem, or the pile's folder relative to the sweep (``alpha_0010/pile_00``).
    alpha : float
        Aspect ratio: the median of length / diameter over the rods (3 significant digits); for
        a photo, the median of that over its set of photos of similar aspect ratio.
    measures : rodvision.measures.PileMeasures
    pile : str or None
        For a photo, a label shared by the photos of one pile
        (:func:`rodvision.report.provenance.pile_labels`); None when nothing says which pile
        it shows (then it counts as a pile of its own). For a simulated pile, its name.
    """

    name: str
    alpha: float
    measures: object
    pile: str | None = None

    @property
    def pile_key(self):
        """What the photos or piles of one pile share: :attr:`pile`, else the sample's own name."""
        return self.pile if self.pile is not None else self.name


@dataclass(frozen=True)
class Source:
    """The experiment or the simulation, as read: its samples and what went wrong.

    Attributes
    ----------
    kind : str
        ``"experiment"`` or ``"simulation"``.
    folder : Path or None
        Where it was read from; None when the input was not given.
    samples : tuple of Sample
        Sorted by alpha, then name.
    info : dict
        ``summary.json`` of the results folder or ``sweep.json`` of the sweep ({} if absent).
    problems : tuple of str
        One line per file that could not be used, or why the input is missing.
    """

    kind: str
    folder: Path | None
    samples: tuple = ()
    info: dict = field(default_factory=dict)
    problems: tuple = ()

    @property
    def alphas(self):
        """The distinct aspect ratios, ascending."""
        return sorted({sample.alpha for sample in self.samples})

    def at_alpha(self, alpha):
        """The samples of one aspect ratio."""
        return [sample for sample in self.samples if sample.alpha == alpha]

    def with_alpha(self, predicate):
        """The samples whose alpha satisfies ``predicate``."""
        return [sample for sample in self.samples if predicate(sample.alpha)]


def measure_photo(photo):
    """Measure the rod table of one photo and return its :class:`Sample`.

    Parameters
    ----------
    photo : (str, float or None)
        The ``P.rods.csv`` path and the photo's box width in D (from ``summary.json``, as
        ``rodvision analyze`` measured it), or None for the rods' extent.
    """
    from rodsim.rodtable import read_rod_table
    from rodvision.measures import measure_pile

    rods_csv, box_width_d = Path(photo[0]), photo[1]
    table = read_rod_table(rods_csv)
    return Sample(rods_csv.name[: -len(".rods.csv")], _alpha(table), measure_pile(table, box_width_d=box_width_d))


def measure_simulated_pile(pile_dir):
    """Measure one finished pile of a sweep (``pile.csv`` and ``pile.json``) as a :class:`Sample`.

    Its box width and rod shape come from its ``pile.json``, as in the sweep itself.
    """
    from rodsim.rodtable import read_pile_meta, read_rod_table
    from rodsim.sweep import PILE_FILE
    from rodvision.measures import measure_simulated

    pile_csv = Path(pile_dir) / PILE_FILE
    table = read_rod_table(pile_csv)
    meta = read_pile_meta(pile_csv) or {}
    name = f"{Path(pile_dir).parent.name}/{Path(pile_dir).name}"
    return Sample(name, _alpha(table), measure_simulated(table, meta, pile_csv.with_suffix(".json")), pile=name)


def load_experiment(results_dir, jobs=1, scheduler=None, progress=True):
    """Measure every photo's rod table in a ``rodvision analyze`` results folder.

    Parameters
    ----------
    results_dir : str or Path or None
        The folder; None when the report has no experiment.
    jobs, scheduler :
        Where the measuring runs, as in :func:`rodsim.tasks.map_tasks`.

    Returns
    -------
    Source

    Raises
    ------
    InputError
        ``results_dir`` is given but is not a folder.
    """
    if results_dir is None:
        return Source("experiment", None, problems=("no experiment given (--experiment)",))
    results_dir = _folder(results_dir, "--experiment")
    info_file = results_dir / "summary.json"
    info = read_json(info_file) if info_file.is_file() else {}
    photos = {Path(row["file"]).stem: row for row in info.get("photos", []) if "file" in row}
    items = [(str(path), _finite_or_none(photos.get(path.name[: -len(".rods.csv")], {}).get("box_width_d")))
             for path in sorted(results_dir.glob(EXPERIMENT_GLOB))]
    failed = tuple(f"{row['file']}: failed in rodvision analyze ({row.get('error', '')})"
                   for row in photos.values() if row.get("status") == "failed")
    if not info_file.is_file():
        failed += (f"{info_file}: missing, so each photo's box is the extent of its rods",)
    source = _measure_all("experiment", results_dir, info, items, measure_photo,
                          f"no {EXPERIMENT_GLOB} in {results_dir}", jobs, scheduler, progress)
    labels = pile_labels({sample.name: photos.get(sample.name, {}) for sample in source.samples}, results_dir)
    samples = [replace(sample, pile=labels[sample.name]) for sample in source.samples]
    return Source(source.kind, source.folder, _grouped_by_alpha(samples), source.info, failed + source.problems)


def load_simulation(sweep_dir, jobs=1, scheduler=None, progress=True):
    """Measure every finished pile (one with a ``done.json``) of a ``rodsim sweep`` folder.

    Parameters and return as for :func:`load_experiment`.
    """
    if sweep_dir is None:
        return Source("simulation", None, problems=("no simulation given (--simulation)",))
    sweep_dir = _folder(sweep_dir, "--simulation")
    info_file = sweep_dir / "sweep.json"
    info = read_json(info_file) if info_file.is_file() else {}
    pile_dirs = [str(done.parent) for done in sorted(sweep_dir.glob(SIMULATION_GLOB))]
    return _measure_all("simulation", sweep_dir, info, pile_dirs, measure_simulated_pile,
                        f"no finished pile ({SIMULATION_GLOB}) in {sweep_dir}", jobs, scheduler, progress)


def _measure_all(kind, folder, info, items, measure, none_found, jobs, scheduler, progress):
    """Measure each item with ``measure`` through map_tasks; collect samples and problems."""
    if not items:
        return Source(kind, folder, info=info, problems=(none_found,))
    samples, problems = [], []
    for item, sample, error in map_tasks(measure, items, jobs=jobs, scheduler=scheduler, desc=f"measuring {kind}",
                                         progress=progress):
        if error is None:
            samples.append(sample)
        else:
            problems.append(f"{item[0] if isinstance(item, tuple) else item}: skipped ({error})")
    samples.sort(key=lambda sample: (sample.alpha, sample.name))
    return Source(kind, folder, tuple(samples), info, tuple(sorted(problems)))


def _grouped_by_alpha(samples):
    """Photos with the alpha of their set: runs of measured alphas within the tolerance of the
    smallest of the run share the run's median (a photo's measured alpha scatters by a few %)."""
    grouped, run = [], []
    for sample in sorted(samples, key=lambda sample: sample.alpha) + [None]:
        if run and (sample is None or sample.alpha > run[0].alpha * (1 + PHOTO_ALPHA_TOLERANCE)):
            alpha = float(f"{np.median([member.alpha for member in run]):.3g}")
            grouped += [replace(member, alpha=alpha) for member in run]
            run = []
        if sample is not None:
            run.append(sample)
    return tuple(sorted(grouped, key=lambda sample: (sample.alpha, sample.name)))


def _alpha(table):
    """Aspect ratio of a rod table: the median of length / diameter, rounded to 3 significant digits."""
    ratio = float(np.median(table["length"] / table["diameter"]))
    return float(f"{ratio:.3g}")


def _finite_or_none(value):
    """``value`` as a float if it is a finite number, else None."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        return None
    return value if np.isfinite(value) else None


def _folder(path, option):
    """The folder ``path``, or an InputError naming ``option``."""
    path = Path(path)
    if not path.is_dir():
        raise InputError(f"{option} {path}: no such folder")
    return path
