"""Cold start: the first ``rodvision analyze`` of one photo with an empty numba cache, beside a warm one.

Both runs are the same command in a fresh Python process (``rodvision analyze PHOTO --out DIR
--no-progress``), with ``NUMBA_CACHE_DIR`` pointing to one temporary folder: empty for the first
run, so that every ``cache=True`` kernel it reaches is compiled (as on a fresh install), and
filled by that run for the second, which loads them. numba then reads and writes only that
folder, not the caches beside the package, which are left as they are. The difference between
the two is the compiling; both include starting Python and importing the packages.

It prints the wall time and the CPU time (user + system of the child process) of each run, and
their ratios. Wall times depend on the machine's load; the CPU times less so.

Run::

    python benchmarks/cold_start.py [--photo sample_images/alpha12_typical.png]
"""

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
DEFAULT_PHOTO = REPO / "sample_images" / "alpha12_typical.png"
ANALYZE = "import sys; from rodvision.cli import main; sys.argv[0] = 'rodvision'; main()"


def _children_cpu_s():
    """CPU seconds (user + system) used so far by this process's finished children."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed_analyze(photo, out_dir, cache_dir):
    """Run ``rodvision analyze`` on ``photo`` in a child process; return (wall s, CPU s).

    Raises
    ------
    RuntimeError
        The command failed (its stderr is in the message).
    """
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache_dir)}
    command = [sys.executable, "-c", ANALYZE, "analyze", str(photo), "--out", str(out_dir), "--no-progress"]
    cpu_before_s = _children_cpu_s()
    start_s = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True)
    wall_s = time.perf_counter() - start_s
    if done.returncode != 0:
        raise RuntimeError(f"rodvision analyze failed ({done.returncode}): {done.stderr.strip()}")
    return wall_s, _children_cpu_s() - cpu_before_s


def main(argv=None):
    """Time the cold and the warm run and print both with their ratios."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--photo", type=Path, default=DEFAULT_PHOTO, help="the photo to analyse")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="rodpiles-cold-") as scratch:
        cache_dir = Path(scratch) / "numba_cache"
        cache_dir.mkdir()
        cold = timed_analyze(args.photo, Path(scratch) / "cold", cache_dir)
        n_cached = sum(1 for path in cache_dir.rglob("*.nbc"))
        warm = timed_analyze(args.photo, Path(scratch) / "warm", cache_dir)
    print(f"rodvision analyze {args.photo.name}, each in a fresh process ({n_cached} .nbc files cached by the cold run)")
    print(f"{'':24}{'wall s':>10}{'CPU s':>10}")
    print(f"{'cold (empty cache)':24}{cold[0]:10.1f}{cold[1]:10.1f}")
    print(f"{'warm (cache filled)':24}{warm[0]:10.1f}{warm[1]:10.1f}")
    print(f"{'cold / warm':24}{cold[0] / warm[0]:10.2f}{cold[1] / warm[1]:10.2f}")
    print(f"{'cold - warm (compiling)':24}{cold[0] - warm[0]:10.1f}{cold[1] - warm[1]:10.1f}")


if __name__ == "__main__":
    main()
