"""The simulated piles' physics beside the paper's (Stokely, Diacou & Franklin 2003).

For each aspect ratio builds paper-sized piles (10 L wide, at least 7 L high, walls) and prints,
measured with the project's own pile measures (rodvision.measures) in the bulk window (at least
1 L from the walls, the floor and the lowest point of the free surface):

- Q = <cos 2 theta> over all rods (paper: about 0.3 in simulation at any alpha; 0.33 in experiment)
- packing fraction in the bulk window (paper: 0.68 +- 0.03 for the alpha = 12 experiment)
- number density times L^2 in the bulk window (paper: scales as 1/L^2 at large alpha, above the
  random-contact-model value of about 10, about 15 implied)
- mean contact number of bulk rods; two rods touch when their exact gap is at most 0.05 D
  (paper: about 3.2 from alpha = 50 on, rising toward about 4.5 as alpha goes to 1)

Each figure is the mean +- standard deviation over the piles (seeds 1 .. N).
Mismatches are findings, not numbers to tune.

    /work/venv/bin/python benchmarks/sim_physics.py                  # alpha 1 2 5 10 20 50 100 1000, one pile each
    /work/venv/bin/python benchmarks/sim_physics.py --alphas 10 20 --piles 3
"""

import argparse
import time

import numpy as np

from rodsim.pile import build_pile
from rodsim.rodtable import pile_cell
from rodvision.measures import measure_pile

GAP_TOL_D = 0.05
PAPER = {  # alpha range -> (Q, contact number, N L^2) as the paper states them; "" where it is silent
    "Q": "~0.3",
    "contacts": lambda alpha: "~3.2" if alpha >= 50 else ("-> 4.5 as alpha -> 1" if alpha <= 2 else ""),
    "NL2": lambda alpha: "~15 (RCM 10)" if alpha >= 100 else "",
}


def pile_figures(pile):
    """Q, bulk packing fraction, bulk N L^2 and bulk mean contact number of one pile (rodvision.measures)."""
    box_width_d, shape = pile_cell(pile.meta)
    s = measure_pile(pile.table, box_width_d=box_width_d, gap_tol_d=GAP_TOL_D, shape=shape, n_bootstrap=0).scalars
    return {"Q": s["Q"], "phi": s["packing_fraction"], "NL2": s["number_density_L2"],
            "contacts": s["contact_number"], "bulk_rods": s["n_rods_bulk"]}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--alphas", type=float, nargs="+", default=[1, 2, 5, 10, 20, 50, 100, 1000])
    parser.add_argument("--piles", type=int, default=1, help="piles per aspect ratio (seeds 1 .. N)")
    parser.add_argument("--shape", choices=("rectangle", "spherocylinder"), default="rectangle")
    args = parser.parse_args()

    print(f"shape {args.shape}; contacts: exact gap <= {GAP_TOL_D} D; bulk window 1 L inside walls, floor, surface")
    print(f"{'alpha':>6} {'piles':>5} {'rods':>6} {'bulk':>5} {'Q (mean+-sd)':>12} {'phi':>12} {'N L^2':>12} {'contacts':>10} "
          f"{'build s':>8} | paper: {'Q':>4} {'contacts':>22} {'N L^2':>13}")
    for alpha in args.alphas:
        figures, rods, seconds = [], 0, 0.0
        for seed in range(1, args.piles + 1):
            started = time.perf_counter()
            pile = build_pile(alpha, seed=seed, shape=args.shape)
            seconds += time.perf_counter() - started
            rods += len(pile.table)
            figures.append(pile_figures(pile))
        mean = {key: np.nanmean([f[key] for f in figures]) for key in figures[0]}
        sd = {key: np.nanstd([f[key] for f in figures], ddof=1) if args.piles > 1 else np.nan for key in figures[0]}
        print(f"{alpha:>6g} {args.piles:>5} {rods / args.piles:>6.0f} {mean['bulk_rods']:>5.0f} "
              f"{mean['Q']:>6.3f}+-{sd['Q']:<5.3f} {mean['phi']:>6.3f}+-{sd['phi']:<5.3f} "
              f"{mean['NL2']:>6.2f}+-{sd['NL2']:<5.2f} {mean['contacts']:>5.2f}+-{sd['contacts']:<4.2f} "
              f"{seconds / args.piles:>8.1f} | {PAPER['Q']:>11} {PAPER['contacts'](alpha):>22} {PAPER['NL2'](alpha):>13}")


if __name__ == "__main__":
    main()
