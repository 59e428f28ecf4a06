"""``rodsim pile``: pour and settle a Monte-Carlo pile of rods, write its rod table and JSON."""

import argparse

from rodsim.protocol import KNOBS, PRESETS, knob_fields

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

How the pile is made (pour, which rods move, when a group has settled, lattice, rotation, floor)
is a set of protocol knobs: --protocol picks a preset (project: this simulator's defaults; paper:
the simulation as the paper describes it; experiment: a dense pour of aligned rods, as the paper's
experiment made its piles), and each knob's own option overrides the preset's value. pile.json
records the preset and every knob (docs/protocols.md).
"""

EPILOG = """\
examples:
  rodsim pile --alpha 12 --seed 1 --out pile.csv
  rodsim pile --alpha 12 --width-d 336 --rods 2000 --out paper_cell.csv
  rodsim pile --alpha 100 --shape spherocylinder --periodic --out sc100.csv
  rodsim pile --alpha 10 --protocol paper --rods 400 --out paper10.csv
  rodsim pile --alpha 12 --protocol experiment --pour-zone funnel --funnel-width-l 3 --out heap.csv
"""


def add_parser(subparsers):
    """Add the ``pile`` subcommand."""
    parser = subparsers.add_parser(
        "pile", help="build a Monte-Carlo rod pile and write its rod table",
        description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--alpha", type=float, required=True, help="aspect ratio L/D, 1 to 1000")
    parser.add_argument("--out", metavar="PILE.csv", required=True, help="rod table to write (the JSON goes beside it)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    add_pile_options(parser)
    parser.set_defaults(func=run)


# argparse destination -> keyword of rodsim.pile.build_pile, for every option add_pile_options adds
PILE_OPTIONS = {"shape": "shape", "width_d": "width_d", "height_d": "height_d", "rods": "n_rods",
                "periodic": "periodic"}
PILE_OPTIONS.update({"protocol": "protocol", **{knob: knob for knob in KNOBS}})


def add_pile_options(parser_or_group, defaults_for_sweep=False):
    """Add the options of :func:`rodsim.pile.build_pile` (see :data:`PILE_OPTIONS`) to a parser or group.

    With ``defaults_for_sweep`` every option defaults to None (``--periodic`` too), so that
    :func:`pile_options` keeps only those given and the rest fall back to build_pile's defaults.
    """
    def default(value):
        return None if defaults_for_sweep else value

    add = parser_or_group.add_argument
    add("--shape", choices=("rectangle", "spherocylinder"), default=default("rectangle"),
        help="rod shape (default rectangle, the shadow of a cut cylinder)")
    add("--width-d", type=float, default=None, metavar="W", help="box width in D (default 10 L)")
    add("--height-d", type=float, default=None, metavar="H",
        help="stop when the pile is this high across the box, in D (default 7 L unless --rods)")
    add("--rods", type=int, default=None, metavar="N", help="stop after pouring N rods")
    add("--periodic", action="store_true", default=default(False),
        help="periodic side boundaries instead of walls")
    add_protocol_options(parser_or_group)


def add_protocol_options(parser_or_group):
    """Add ``--protocol`` and one option per protocol knob (default None: the preset's value)."""
    add = parser_or_group.add_argument
    add("--protocol", choices=tuple(PRESETS), default=None,
        help="preset of the protocol knobs below (default project); a knob given overrides it")
    for spec in knob_fields():
        meta = spec.metadata
        project = "" if spec.default is None else f" (project: {spec.default})"
        add("--" + spec.name.replace("_", "-"), type=meta["kind"], choices=meta["choices"], default=None,
            metavar=None if meta["choices"] else {int: "N", float: "X"}[meta["kind"]], help=meta["help"] + project)


def pile_options(args):
    """The build_pile keywords of the pile options in ``args`` that are not None."""
    return {keyword: getattr(args, name) for name, keyword in PILE_OPTIONS.items() if getattr(args, name) is not None}


def run(args):
    """Build the pile, write it, print a one-line summary; return 0."""
    from rodsim.pile import build_pile, write_pile

    pile = build_pile(args.alpha, args.seed, **pile_options(args), progress=True)
    write_pile(pile, args.out)
    meta = pile.meta
    print(f"{args.out}: {meta['rods']} rods, box {meta['box_width']:g} D wide, "
          f"{meta['attempted_moves']} moves attempted in {meta['wall_time_s']:.1f} s")
    return 0
