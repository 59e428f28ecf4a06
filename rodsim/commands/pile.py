"""``rodsim pile``: pour and settle a Monte-Carlo pile of rods, write its rod table and JSON."""

import argparse

DESCRIPTION = """\
Build a two-dimensional pile of rods of aspect ratio ALPHA (diameter 1 D, length ALPHA D) the way
Stokely, Diacou & Franklin (2003) simulated theirs: groups of rods are placed at random above the
pile and settle by Monte-Carlo moves that never go upward and never let two rods overlap; the
next group is poured when the potential energy stops falling. The pile is finished when it is
--height-d high across the box, or after --rods N rods.

Writes two files:

  OUT          the rod table (CSV: x, y, angle_deg, length, diameter; D, floor y = 0,
               walls at x = 0 and x = box_width)
  OUT_STEM.json  every parameter, the seed, box_width (D), attempted and accepted moves, the
               wall time, per-group settling figures and the package version

The same parameters and --seed give the same pile, bit for bit.
"""

EPILOG = """\
examples:
  rodsim pile --alpha 12 --seed 1 --out pile.csv
  rodsim pile --alpha 12 --width-d 336 --rods 2000 --out paper_cell.csv
  rodsim pile --alpha 100 --shape spherocylinder --periodic --out sc100.csv
"""


def add_parser(subparsers):
    """Add the ``pile`` subcommand."""
    parser = subparsers.add_parser(
        "pile", help="build a Monte-Carlo rod pile and write its rod table",
        description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--alpha", type=float, required=True, help="aspect ratio L/D, 1 to 1000")
    parser.add_argument("--out", metavar="PILE.csv", required=True, help="rod table to write (the JSON goes beside it)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--shape", choices=("rectangle", "spherocylinder"), default="rectangle",
                        help="rod shape (default rectangle, the shadow of a cut cylinder)")
    parser.add_argument("--width-d", type=float, default=None, metavar="W", help="box width in D (default 10 L)")
    parser.add_argument("--height-d", type=float, default=None, metavar="H",
                        help="stop when the pile is this high across the box, in D (default 7 L unless --rods)")
    parser.add_argument("--rods", type=int, default=None, metavar="N", help="stop after pouring N rods")
    parser.add_argument("--max-step-d", type=float, default=None, metavar="S",
                        help="longest distance a point of a rod travels in one move, in D (default L/6)")
    parser.add_argument("--window", type=int, default=None, metavar="MOVES",
                        help="energy window in attempted moves (default 10 per rod that can still move)")
    parser.add_argument("--energy-tol", type=float, default=1e-3, metavar="D",
                        help="settled when the centre heights fell by less than this per moving rod over the "
                             "window, in D (default 0.001)")
    parser.add_argument("--group-size", type=int, default=None, metavar="N",
                        help="rods poured per group (default 5 per rod length of box width)")
    parser.add_argument("--lattice-d", type=float, default=None, metavar="A",
                        help="snap centres to a lattice of this spacing in D, as in the paper (default continuous)")
    parser.add_argument("--periodic", action="store_true", help="periodic side boundaries instead of walls")
    parser.set_defaults(func=run)


def run(args):
    """Build the pile, write it, print a one-line summary; return 0."""
    from rodsim.pile import build_pile, write_pile

    pile = build_pile(
        args.alpha, args.seed, shape=args.shape, width_d=args.width_d, height_d=args.height_d,
        n_rods=args.rods, max_step_d=args.max_step_d, window=args.window, energy_tol=args.energy_tol,
        group_size=args.group_size, lattice_d=args.lattice_d, periodic=args.periodic, progress=True,
    )
    write_pile(pile, args.out)
    meta = pile.meta
    print(f"{args.out}: {meta['rods']} rods, box {meta['box_width']:g} D wide, "
          f"{meta['attempted_moves']} moves attempted in {meta['wall_time_s']:.1f} s")
    return 0
