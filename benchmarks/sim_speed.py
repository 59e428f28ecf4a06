"""Speed of the Monte-Carlo simulator, against a rigid-body pile (pymunk) of the same rods.

Prints, after numba has compiled (``cache=True``):

1. attempted moves per second in a settled pile (paper-sized: 10 L wide, 7 L high) at several
   aspect ratios, on one core, with the ratio to alpha = 10 (target: >= 2 M/s, and no slower
   at alpha = 1000 than at 10);
2. wall time to a finished paper-sized pile (targets: alpha 12 <= 5 s, alpha 1000 <= 60 s);
3. the rigid-body baseline: the same number of alpha = 12 rods in the same box, poured the same
   way and stepped until each group rests (:func:`rodsim.rigid.build_rigid_pile`, friction 0.5),
   beside our pile of those rods (target: ours >= 10 x faster).

Both the wall time (``perf_counter``) and the CPU time of this process (``process_time``) are
printed: the machine may be shared, and CPU time is the fairer figure then.

    /work/venv/bin/python benchmarks/sim_speed.py            # everything (a few minutes)
    /work/venv/bin/python benchmarks/sim_speed.py --quick    # alpha 10 and 100 only, 400 pymunk rods
"""

import argparse
import time

import numpy as np

from rodsim.pile import build_pile, pile_state
from rodsim.rigid import build_rigid_pile
from rodsim.settle import settle

TIMED_MOVES = 400_000


def timed(function, *args, **kwargs):
    """Run ``function``; return its result, wall seconds and CPU seconds."""
    wall, cpu = time.perf_counter(), time.process_time()
    result = function(*args, **kwargs)
    return result, time.perf_counter() - wall, time.process_time() - cpu


def moves_per_second(pile, n_moves=TIMED_MOVES, seed=12345):
    """Attempted moves per second on the settled pile (all rods may be picked; never stops early)."""
    rods, box, cells = pile_state(pile.table, pile.meta)
    active = np.arange(rods.x.size, dtype=np.int64)
    (attempted, accepted, _, _), wall, cpu = timed(settle, active, rods, box, cells, n_moves, -np.inf, n_moves, seed)
    return attempted / wall, attempted / cpu, accepted / attempted


def capped_groups(pile):
    """"k of n": groups that stopped at the attempt cap rather than by the energy window."""
    groups = pile.meta["groups"]
    return f"{sum(g['settled_by'] != 'energy_window' for g in groups)} of {len(groups)}"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="alpha 10 and 100 only, 400 rods for pymunk")
    args = parser.parse_args()
    alphas = (10, 100) if args.quick else (10, 12, 100, 1000)
    pymunk_sizes = (400,) if args.quick else (400, 2000)

    build_pile(12, seed=0, n_rods=20)  # compile (or load the numba cache)

    print("1-2. paper-sized piles (10 L wide, 7 L high) and moves/s in them when settled")
    print(f"{'alpha':>6} {'rods':>5} {'build wall s':>12} {'build cpu s':>11} {'moves':>10} "
          f"{'settled M moves/s wall':>22} {'cpu':>6} {'vs alpha 10 (cpu)':>17} {'accepted':>8} {'capped groups':>13}")
    reference = None
    for alpha in alphas:
        pile, wall, cpu = timed(build_pile, alpha, seed=1)
        rate_wall, rate_cpu, accepted = moves_per_second(pile)
        reference = reference or rate_cpu
        print(f"{alpha:>6} {len(pile.table):>5} {wall:>12.2f} {cpu:>11.2f} {pile.meta['attempted_moves']:>10} "
              f"{rate_wall / 1e6:>22.2f} {rate_cpu / 1e6:>6.2f} {rate_cpu / reference:>17.2f} {accepted:>8.3f} "
              f"{capped_groups(pile):>13}")

    print("\n3. against the rigid-body engine (pymunk): alpha 12 rods, box 10 L wide")
    print(f"{'rods':>5} {'ours wall s':>11} {'ours cpu s':>10} {'pymunk wall s':>13} {'pymunk cpu s':>12} "
          f"{'steps':>7} {'rested':>6} {'ratio (cpu)':>11}")
    for n_rods in pymunk_sizes:
        _, ours_wall, ours_cpu = timed(build_pile, 12, seed=1, n_rods=n_rods, width_d=120.0)
        rigid, theirs_wall, theirs_cpu = timed(build_rigid_pile, 12, seed=1, n_rods=n_rods, width_d=120.0)
        steps = rigid.meta["steps"]
        rested = all(group["settled_by"] == "rest" for group in rigid.meta["groups"])
        print(f"{n_rods:>5} {ours_wall:>11.2f} {ours_cpu:>10.2f} {theirs_wall:>13.2f} {theirs_cpu:>12.2f} "
              f"{steps:>7} {str(rested):>6} {theirs_cpu / ours_cpu:>11.1f}")


if __name__ == "__main__":
    main()
