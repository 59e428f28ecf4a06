"""Go on moving every rod of a finished pile: a check of the stopping rule.

:func:`continue_pile` gives every rod of a pile a fixed number of further attempted moves with
the settling kernel of :mod:`rodsim.settle` (the moves of :func:`rodsim.pile.build_pile`: down or
sideways, never overlapping), with no energy window to stop it. A pile that had truly come to
rest changes little; the drift of its measures shows how much the stopping rule left undone.
"""

import time

import numpy as np
import pandas as pd

from rodsim import __version__
from rodsim.errors import InputError
from rodsim.pile import Pile, pile_state
from rodsim.rodtable import normalize_angle_deg
from rodsim.settle import settle

CHUNK_ATTEMPTS_PER_ROD = 25  # moves are run in chunks of this many attempts per rod (for the progress bar)


def _chunk_seed(seed, chunk):
    """The 32-bit seed of numba's generator for one chunk of moves, derived from ``seed``."""
    return int(np.random.SeedSequence([seed, chunk]).generate_state(1)[0])


def continue_pile(pile, attempts_per_rod, seed=0, progress=False):
    """Give every rod of ``pile`` ``attempts_per_rod`` more attempted moves, on average.

    Parameters
    ----------
    pile : rodsim.pile.Pile
        A finished pile (its ``meta`` as :func:`rodsim.pile.build_pile` writes it).
    attempts_per_rod : int
        Attempted moves per rod: ``attempts_per_rod * n_rods`` moves in all, each of a rod
        picked at random among all of them. 0 returns the pile unchanged.
    seed : int
        Seed of the moves; the same pile and seed give the same result bit for bit.
    progress : bool
        Show a tqdm progress bar (in attempts per rod).

    Returns
    -------
    Pile
        The moved pile. Rods that never moved keep their rows bit for bit. Its ``meta`` is the
        parent's, plus ``continuations``: one record per continuation so far, in order
        (``attempts_per_rod``, ``seed``, ``moving_rods``, ``attempted_moves``,
        ``accepted_moves``, ``energy_drop_d`` (sum of centre heights lost, D), ``rods_moved``,
        ``wall_time_s``, ``version``).

    Raises
    ------
    InputError
        A negative or fractional ``attempts_per_rod`` or a bad ``seed``.
    """
    from tqdm import tqdm

    started = time.perf_counter()
    if isinstance(attempts_per_rod, bool) or not float(attempts_per_rod).is_integer() or attempts_per_rod < 0:
        raise InputError(f"attempts_per_rod: must be a whole number >= 0, got {attempts_per_rod!r}")
    if not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0:
        raise InputError(f"seed: must be a whole number >= 0, got {seed!r}")
    attempts_per_rod = int(attempts_per_rod)
    rods, box, cells = pile_state(pile.table, pile.meta)
    start = (rods.x.copy(), rods.y.copy(), rods.theta.copy())
    n = rods.x.size
    active = np.arange(n, dtype=np.int64)
    attempted = accepted = 0
    drop = 0.0
    with tqdm(total=attempts_per_rod, unit="attempt/rod", desc="continuing", disable=not progress) as bar:
        for chunk, first in enumerate(range(0, attempts_per_rod, CHUNK_ATTEMPTS_PER_ROD)):
            size = min(CHUNK_ATTEMPTS_PER_ROD, attempts_per_rod - first)
            # a window of 1 move and a tolerance of -inf: the energy never stops the moves
            chunk_attempted, chunk_accepted, chunk_drop, _ = settle(
                active, rods, box, cells, 1, -np.inf, size * n, _chunk_seed(seed, chunk))
            attempted += chunk_attempted
            accepted += chunk_accepted
            drop += chunk_drop
            bar.update(size)

    moved = (rods.x != start[0]) | (rods.y != start[1]) | (rods.theta != start[2])
    table = pile.table.copy()
    table.loc[moved, "x"] = rods.x[moved]
    table.loc[moved, "y"] = rods.y[moved]
    table.loc[moved, "angle_deg"] = normalize_angle_deg(np.rad2deg(rods.theta[moved]))
    record = {
        "attempts_per_rod": attempts_per_rod,
        "seed": int(seed),
        "moving_rods": int(n),
        "attempted_moves": int(attempted),
        "accepted_moves": int(accepted),
        "energy_drop_d": float(drop),
        "rods_moved": int(moved.sum()),
        "wall_time_s": time.perf_counter() - started,
        "version": __version__,
    }
    meta = {**pile.meta, "continuations": list(pile.meta.get("continuations", [])) + [record]}
    return Pile(table=pd.DataFrame(table), meta=meta)
