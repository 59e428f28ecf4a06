"""Two checks of the stopping rule of rodsim piles (issue 16, item 6).

1. Continuation: each finished pile (the default protocol, 10 L wide, 7 L high) goes on with
   every rod mobile (:func:`rodsim.continuation.continue_pile`) for 100 attempted moves per rod,
   then 900 more (1000 in all). Printed: each measure of the finished pile and its drift
   (continued less finished) after 100 and 1000 attempts per rod, mean +- standard error over
   the piles. A pile that had come to rest drifts by much less than the spread between piles.
2. The paper's own test ("All piles are at least 7 particle lengths high and we have checked to
   ensure that additional pourings do not appreciably change the pile's statistics"): piles of
   one alpha poured to heights 3, 5, 7 and 10 L, and their bulk measures.

Measures are rodvision.measures.measure_pile's: Q over all rods (``Q``), Q in the bulk window
(``Q_bulk``), the bulk packing fraction (``phi``), the bulk mean contact number at the default
gap tolerance (``contacts``), and for the continuation the mean height each rod's centre lost
(``drop_d``, D). The bulk window is 1 L inside the walls, the floor and the lowest point of the
free surface. Piles have seeds 1 .. N, continuations seed 1000 + pile seed.

    /work/venv/bin/python benchmarks/stopping_rule.py            # about 10 minutes on 2 idle cores
    /work/venv/bin/python benchmarks/stopping_rule.py --quick    # about 2 minutes
"""

import argparse
import time

import numpy as np

from rodsim.continuation import continue_pile
from rodsim.pile import build_pile
from rodsim.rodtable import pile_cell
from rodvision.measures import measure_pile

MEASURES = ("Q", "Q_bulk", "phi", "contacts")
HEIGHTS_L = (3, 5, 7, 10)
CONTINUATIONS = (100, 900)  # attempts per rod, one after the other: 100, then 1000 in all
CONTINUATION_SEED = 1000


def pile_measures(pile):
    """The measures of one pile (see the module doc), from rodvision.measures.measure_pile."""
    box_width_d, shape = pile_cell(pile.meta)
    s = measure_pile(pile.table, box_width_d=box_width_d, shape=shape, n_bootstrap=0, with_curves=False).scalars
    return {"Q": s["Q"], "Q_bulk": s["Q_bulk"], "phi": s["packing_fraction"], "contacts": s["contact_number"],
            "bulk_rods": s["n_rods_bulk"]}


def mean_se(values):
    """'mean +- standard error' of the finite values (the error is '?' with one value)."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return "nan"
    if values.size == 1:
        return f"{values[0]:+.4f} +- ?"
    return f"{values.mean():+.4f} +- {values.std(ddof=1) / np.sqrt(values.size):.4f}"


def drift_rows(alpha, piles):
    """Rows of the continuation table for one alpha: the finished piles, and the drift after each continuation."""
    finished, drifts = [], {total: [] for total in np.cumsum(CONTINUATIONS)}
    for seed in range(1, piles + 1):
        pile = build_pile(alpha, seed=seed)
        start = pile_measures(pile)
        finished.append(start)
        continued, total = pile, 0
        for attempts in CONTINUATIONS:
            continued = continue_pile(continued, attempts, seed=CONTINUATION_SEED + seed)
            total += attempts
            after = pile_measures(continued)
            drift = {key: after[key] - start[key] for key in MEASURES}
            drift["drop_d"] = float((pile.table.y - continued.table.y).mean())
            drift["moved"] = continued.meta["continuations"][-1]["rods_moved"] / len(pile.table)
            drifts[total].append(drift)
    rows = [(f"{alpha:g}", "finished", f"{np.mean([f['bulk_rods'] for f in finished]):.0f}",
             *[mean_se([f[key] for f in finished]) for key in MEASURES], "", "")]
    for total, found in drifts.items():
        rows.append((f"{alpha:g}", f"drift +{total}/rod", "",
                     *[mean_se([d[key] for d in found]) for key in (*MEASURES, "drop_d")],
                     f"{np.mean([d['moved'] for d in found]):.2f}"))
    return rows


def height_rows(alpha, piles):
    """Rows of the height table for one alpha: bulk measures of piles poured to each height."""
    rows = []
    for height_L in HEIGHTS_L:
        found = [pile_measures(build_pile(alpha, seed=seed, height_d=height_L * alpha)) for seed in range(1, piles + 1)]
        rows.append((f"{alpha:g}", f"{height_L:g}", f"{np.mean([f['bulk_rods'] for f in found]):.0f}",
                     *[mean_se([f[key] for f in found]) for key in MEASURES]))
    return rows


def print_table(header, rows):
    widths = [max(len(str(cell)) for cell in column) for column in zip(header, *rows)]
    for row in (header, *rows):
        print("  ".join(str(cell).rjust(width) for cell, width in zip(row, widths)))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="fewer piles (about 2 minutes)")
    parser.add_argument("--alphas", type=float, nargs="+", default=[10, 50], help="aspect ratios of both checks")
    parser.add_argument("--piles", type=int, help="piles per cell (default 6 for the drift, 4 per height; 3 and 2 with --quick)")
    args = parser.parse_args()
    drift_piles = args.piles or (3 if args.quick else 6)
    height_piles = args.piles or (2 if args.quick else 4)

    started = time.perf_counter()
    print(f"Continuation with every rod mobile ({drift_piles} piles per alpha, 10 L x 7 L, mean +- standard error; "
          "'moved': fraction of rods that moved at all)")
    rows = [row for alpha in args.alphas for row in drift_rows(alpha, drift_piles)]
    print_table(("alpha", "", "bulk rods", *MEASURES, "drop_d", "moved"), rows)
    print(f"\nBulk measures against pile height ({height_piles} piles per height, mean +- standard error)")
    rows = [row for alpha in args.alphas for row in height_rows(alpha, height_piles)]
    print_table(("alpha", "height/L", "bulk rods", *MEASURES), rows)
    print(f"\n{time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
