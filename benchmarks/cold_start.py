"""Cold start: the first ``rodvision analyze`` of one photo with an empty numba cache, beside a warm one.

Every run is the same command in a fresh Python process (``rodvision analyze PHOTO --out DIR
--no-progress``), with ``NUMBA_CACHE_DIR`` pointing to a temporary folder: empty for a cold run,
so that every ``cache=True`` kernel it reaches is compiled (as on a fresh install), and filled by
a cold run for the warm one, which loads them. numba then reads and writes only that folder, not
the caches beside the package, which are left as they are. Two cold runs, each with its own
cache: as ``analyze`` runs on a fresh install, compiling the measures' kernels in a child process
beside the detection (:mod:`rodvision.measures.warmup`), and the baseline without that warm-up,
all in one process. The difference between a cold and the warm run is the compiling; all
include starting Python and importing the packages.

It prints the wall time and the CPU time (user + system of the process and of the processes it
started) of each run, and their ratios: medians of ``--repeats`` runs of each kind (the
machine's load moves one run by several seconds; the CPU times less so). Then, from numba's
``numba:compile`` events in the cold run without warm-up of median wall time, the CPU time spent
compiling: in all, per module of ``rodvision`` and ``rodsim``, and per kernel (each with what it
compiled for itself: numba's own implementations of numpy functions it calls, and the kernels it
calls, if no kernel compiled them before), the kernels compiled for more than one signature, and
how many functions were compiled.

Run::

    python benchmarks/cold_start.py [--photo sample_images/alpha12_typical.png] [--kernels 15] [--repeats 3]
"""

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
DEFAULT_PHOTO = REPO / "sample_images" / "alpha12_typical.png"
PROJECT_PACKAGES = ("rodvision", "rodsim")


def _children_cpu_s():
    """CPU seconds (user + system) used so far by this process's finished children."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed_analyze(photo, out_dir, cache_dir, compile_log, warm_up=True):
    """Run ``rodvision analyze`` on ``photo`` in a child process; return (wall s, CPU s).

    The child writes what it compiled to ``compile_log`` (see :func:`_record_compiles`); without
    ``warm_up`` it starts no warm-up of the measures' kernels.

    Raises
    ------
    RuntimeError
        The command failed (its stderr is in the message).
    """
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir)}
    command = [sys.executable, str(Path(__file__).resolve()), "--child", str(compile_log), str(int(warm_up)),
               "analyze", str(photo), "--out", str(out_dir), "--no-progress"]
    cpu_before_s = _children_cpu_s()
    start_s = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    wall_s = time.perf_counter() - start_s
    if done.returncode != 0:
        raise RuntimeError(f"rodvision analyze failed ({done.returncode}): {done.stderr.strip()}")
    return wall_s, _children_cpu_s() - cpu_before_s


def _record_compiles(compile_log, warm_up, argv):
    """In the child: run ``rodvision`` with ``argv``, writing one JSON record per numba compile
    to ``compile_log`` at exit: the function, its signature, its depth of nesting, and the CPU
    seconds of the compile, in all and without the compiles nested in it. Without ``warm_up``,
    the measures' warm-up takes the cache as filled and starts nothing."""
    import atexit

    import numba.core.event as event

    if not warm_up:
        import rodvision.measures.warmup

        rodvision.measures.warmup.kernels_cached = lambda: True

    records, open_compiles = [], []

    class Recorder(event.Listener):
        def on_start(self, ev):
            open_compiles.append([ev.data["dispatcher"].py_func, str(ev.data["args"]), time.process_time(), 0.0])

        def on_end(self, ev):
            func, signature, start_s, nested_s = open_compiles.pop()
            total_s = time.process_time() - start_s
            if open_compiles:
                open_compiles[-1][3] += total_s
            records.append({"module": func.__module__, "name": func.__qualname__, "signature": signature,
                            "depth": len(open_compiles), "total_s": total_s, "own_s": total_s - nested_s})

    event.register("numba:compile", Recorder())
    atexit.register(lambda: Path(compile_log).write_text(json.dumps(records)))
    from rodvision.cli import main

    sys.argv = ["rodvision", *argv]
    main()


def _is_project(record):
    return record["module"].split(".")[0] in PROJECT_PACKAGES


def compile_figures(records):
    """What the cold run compiled, from its records (:func:`_record_compiles`).

    Returns
    -------
    dict
        ``total_s`` (CPU s compiling), ``n_compiled`` (functions and numba implementations
        compiled), ``n_kernels`` (of them, project kernels), ``per_module`` ({module: CPU s}),
        ``per_kernel`` ([(module.name, CPU s)], most first), ``repeated`` ({module.name: number
        of signatures} of the project kernels compiled more than once).

    A compile's CPU time goes to the innermost project kernel whose compile it is part of
    (numba's implementation of ``np.empty`` to the kernel that calls it), so that the figures
    add up to ``total_s``.
    """
    per_kernel, signatures = defaultdict(float), defaultdict(set)
    # Records end innermost first: a compile's own time waits for the project kernel around it.
    waiting = defaultdict(float)  # depth -> CPU s of numba's compiles nested at that depth, not yet placed
    for record in records:
        depth, own_s = record["depth"], record["own_s"] + waiting.pop(record["depth"] + 1, 0.0)
        if _is_project(record):
            name = f"{record['module']}.{record['name']}"
            per_kernel[name] += own_s
            signatures[name].add(record["signature"])
        else:
            waiting[depth] += own_s
    if any(waiting.values()):
        per_kernel["(numba, outside any kernel)"] += sum(waiting.values())
    per_module = defaultdict(float)
    for name, seconds in per_kernel.items():
        per_module[name.rsplit(".", 1)[0]] += seconds
    return {
        "total_s": sum(record["total_s"] for record in records if record["depth"] == 0),
        "n_compiled": len(records),
        "n_kernels": sum(_is_project(record) for record in records),
        "per_module": dict(sorted(per_module.items(), key=lambda item: -item[1])),
        "per_kernel": sorted(per_kernel.items(), key=lambda item: -item[1]),
        "repeated": {name: len(found) for name, found in signatures.items() if len(found) > 1},
    }


def _cold_and_warm(photo, scratch, warmed_first):
    """Two cold runs (:func:`timed_analyze`), without and with the measures' warm-up (in that
    order unless ``warmed_first``), each with a new, empty numba cache in ``scratch``, then a
    warm run: ((wall s, CPU s) of each, .nbc files the cold run without warm-up cached, its
    compile records, how many functions the warm run compiled)."""
    cold = {}
    for warm_up in (True, False) if warmed_first else (False, True):
        folder = scratch / ("warmed" if warm_up else "plain")
        folder.mkdir()
        cold[warm_up] = timed_analyze(photo, folder / "out", folder / "cache", folder / "compiles.json", warm_up=warm_up)
    plain, warmed = cold[False], cold[True]
    n_cached = sum(1 for path in (scratch / "plain" / "cache").rglob("*.nbc"))
    warm = timed_analyze(photo, scratch / "warm", scratch / "plain" / "cache", scratch / "warm.json")
    records = json.loads((scratch / "plain" / "compiles.json").read_text())
    return plain, warmed, warm, n_cached, records, len(json.loads((scratch / "warm.json").read_text()))


def main(argv=None):
    """Time the cold runs and the warm one and print them with their ratios, then the compiling."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--photo", type=Path, default=DEFAULT_PHOTO, help="the photo to analyse")
    parser.add_argument("--kernels", type=int, default=15, metavar="N", help="how many kernels to list (default: %(default)s)")
    parser.add_argument("--repeats", type=int, default=3, metavar="N",
                        help="runs of each kind, each cold run with a new cache; medians printed (default: %(default)s)")
    args = parser.parse_args(argv)
    if args.repeats < 1:
        parser.error(f"--repeats: must be at least 1, got {args.repeats}")
    runs = []
    for index in range(args.repeats):
        with tempfile.TemporaryDirectory(prefix="rodpiles-cold-") as scratch:
            runs.append(_cold_and_warm(args.photo, Path(scratch), warmed_first=index % 2 == 1))
    plain, warmed, warm = (np.median([run[which] for run in runs], axis=0) for which in range(3))
    walls_s = {which: ", ".join(f"{run[which][0]:.1f}" for run in runs) for which in range(2)}
    # the compiling of the run whose cold wall time without warm-up is the median (the lower middle one of an even number)
    _, _, _, n_cached, records, n_warm_compiled = sorted(runs, key=lambda run: run[0][0])[(len(runs) - 1) // 2]
    figures = compile_figures(records)
    print(f"rodvision analyze {args.photo.name}, each in a fresh process ({n_cached} .nbc files cached by a cold run); "
          f"medians of {len(runs)} runs of each (cold wall s without warm-up: {walls_s[0]}; with: {walls_s[1]})")
    print(f"{'':34}{'wall s':>10}{'CPU s':>10}")
    rows = [("cold, no warm-up (empty cache)", plain), ("cold, measures warmed beside", warmed), ("warm (cache filled)", warm)]
    for name, (wall_s, cpu_s) in rows:
        print(f"{name:34}{wall_s:10.1f}{cpu_s:10.1f}")
    for name, cold in rows[:2]:
        print(f"{name.split(' (')[0] + ' / warm':34}{cold[0] / warm[0]:10.2f}{cold[1] / warm[1]:10.2f}")
    print(f"{'with warm-up / without':34}{warmed[0] / plain[0]:10.2f}{warmed[1] / plain[1]:10.2f}")
    print(f"\nthe median cold run without warm-up: {figures['total_s']:.1f} s CPU in numba compiles: {figures['n_compiled']} functions compiled, "
          f"{figures['n_kernels']} of them kernels of {' and '.join(PROJECT_PACKAGES)}; warm run: {n_warm_compiled} compiled")
    print("CPU s compiling per module (numba's implementations counted with the kernel that calls them):")
    for module, seconds in figures["per_module"].items():
        print(f"  {seconds:6.2f}  {module}")
    print(f"the {args.kernels} costliest kernels:")
    for name, seconds in figures["per_kernel"][: args.kernels]:
        print(f"  {seconds:6.2f}  {name}")
    repeated = ", ".join(f"{name} ({n})" for name, n in figures["repeated"].items()) or "none"
    print(f"kernels compiled for several signatures: {repeated}")


if __name__ == "__main__":
    if len(sys.argv) > 2 and sys.argv[1] == "--child":
        _record_compiles(sys.argv[2], sys.argv[3] == "1", sys.argv[4:])
    else:
        main()
