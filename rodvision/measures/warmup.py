"""Compile the pile measures' numba kernels ahead of need, in a process of their own.

On a fresh install the first ``rodvision analyze`` compiles the measures' kernels (about 7 s of
CPU) only after it has found the rods of the first photo. Started beside the detection, in a
second process on another core, that compiling is done and in numba's cache by the time the
first photo is measured, which then loads it: the first run is shorter by about that much, for
a little more CPU time (the child's Python and imports). Nothing is started once the cache holds
the kernels, nor where no process can be started.

Run as ``python -m rodvision.measures.warmup``: measures a small random pile, as ``analyze``
measures a photo's rods, and exits.
"""

import contextlib
import subprocess
import sys

import numpy as np
import pandas as pd
from numba.core.registry import CPUDispatcher

from rodvision.measures import arrangement, convex, measure_pile, powerlaw

#: The modules all of whose kernels a photo's measures compile (they compile some of
#: ``rodsim.geometry``'s too, which the simulator shares).
KERNEL_MODULES = (arrangement, convex, powerlaw)
#: Width (D) of the box of the practice pile.
PRACTICE_BOX_D = 100.0


def _kernels_of(module):
    """The numba kernels defined in ``module``."""
    return [value for value in vars(module).values()
            if isinstance(value, CPUDispatcher) and value.py_func.__module__ == module.__name__]


def kernels_cached():
    """Whether numba's cache holds the kernels of :data:`KERNEL_MODULES`, for their source as it is.

    Reads numba's cache index of each kernel (numba's private API: if that changes, or numba
    runs without its JIT, the answer is True, so that nothing is started).
    """
    try:
        return all(kernel._cache._cache_file._load_index() for module in KERNEL_MODULES for kernel in _kernels_of(module))
    except AttributeError:
        return True


@contextlib.contextmanager
def compiling_in_background():
    """Within the block, compile the measures' kernels in a child process if the cache lacks
    them; the child is stopped when the block ends, if it has not finished."""
    child = None
    if not kernels_cached():
        try:
            child = subprocess.Popen([sys.executable, "-m", __name__], stdin=subprocess.DEVNULL,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        except OSError:  # no process to be had: the command compiles them itself, as without
            child = None
    try:
        yield child
    finally:
        if child is not None and child.poll() is None:
            child.terminate()
            child.wait()


def practice_pile(n_rods=300, length_d=12.0, width_d=PRACTICE_BOX_D, height_d=40.0, seed=0):
    """A rod table of ``n_rods`` rods at random places and angles in a box (they may cross):
    enough voids, contacts and bulk rods for every kernel that :func:`measure_pile` reaches."""
    rng = np.random.default_rng(seed)
    return pd.DataFrame({
        "x": rng.uniform(length_d / 2, width_d - length_d / 2, n_rods),
        "y": rng.uniform(0.5, height_d, n_rods),
        "angle_deg": rng.uniform(-90.0, 90.0, n_rods),
        "length": length_d,
        "diameter": 1.0,
    })


def main():
    """Measure :func:`practice_pile` as ``rodvision analyze`` measures a photo's rods."""
    measure_pile(practice_pile(), box_width_d=PRACTICE_BOX_D, with_curves=False, n_bootstrap=1)


if __name__ == "__main__":
    main()
