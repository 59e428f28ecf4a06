"""``rodsim pile``: pour and settle a pile of rods (Monte Carlo or rigid body), write its rod table and JSON."""

import argparse
import inspect

from rodsim.errors import InputError

from rodsim.cli_common import add_progress_option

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

With --engine rigid the rods are poured the same way (the project preset's pour) but fall and rest
under a frictional rigid-body engine (pymunk; --friction, --restitution); the Monte-Carlo options
(the protocol knobs, --periodic) do not apply to it.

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
  rodsim pile --engine rigid --friction 0.5 --restitution 0.1 --alpha 12 --seed 1 --out pile.csv
"""


def add_parser(subparsers):
    """Add the ``pile`` subcommand."""
    parser = subparsers.add_parser(
        "pile", help="build a Monte-Carlo rod pile and write its rod table",
        description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--alpha", type=float, required=True, help="aspect ratio L/D, 1 to 1000")
    parser.add_argument("--out", metavar="PILE.csv", required=True, help="rod table to write (the JSON goes beside it)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    add_progress_option(parser)
    add_pile_options(parser)
    add_engine_options(parser)
    parser.set_defaults(func=run, pile_defaults={name: parser.get_default(name) for name in PILE_OPTIONS})


ENGINE_OPTIONS = {"engine": "engine", "friction": "friction", "restitution": "restitution"}
"""argparse destination -> pile-option keyword of the engine options (``engine`` picks the builder of
:data:`rodsim.sweep.ENGINES`)."""


def add_engine_options(parser, defaults_for_sweep=False):
    """Add ``--engine`` and the rigid engine's ``--friction`` and ``--restitution``.

    With ``defaults_for_sweep`` ``--engine`` defaults to None, so that a batch of Monte-Carlo
    piles records no engine among its pile options (:func:`engine_options`).
    """
    parser.add_argument("--engine", choices=("monte-carlo", "rigid"), default=None if defaults_for_sweep else
                        "monte-carlo", help="monte-carlo (the paper's method, default) or rigid (pymunk, with friction)")
    parser.add_argument("--friction", type=float, default=None, metavar="MU",
                        help="rigid engine: friction coefficient between rods and with the box (default 0.5)")
    parser.add_argument("--restitution", type=float, default=None, metavar="E",
                        help="rigid engine: coefficient of restitution, 0 to 1 (default 0.1)")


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


def engine_options(args, options):
    """The pile options of a batch (sweep, study) with its engine's: ``options`` (those of
    :func:`pile_options`) for the Monte Carlo, with ``engine``, ``friction`` and ``restitution``
    (those given) for ``--engine rigid``.

    Raises
    ------
    InputError
        ``--friction`` or ``--restitution`` without ``--engine rigid``, or a Monte-Carlo option
        with it (naming the option).
    """
    if args.engine != "rigid":
        for name in ("friction", "restitution"):
            if getattr(args, name) is not None:
                raise InputError(f"--{name}: applies to --engine rigid only")
        return dict(options)
    from rodsim.rigid import build_rigid_pile

    takes = inspect.signature(build_rigid_pile).parameters
    flags = {keyword: name for name, keyword in PILE_OPTIONS.items()}
    for keyword in options:
        if keyword not in takes:
            raise InputError(f"--{flags.get(keyword, keyword).replace('_', '-')}: a Monte-Carlo option, "
                             "not used by --engine rigid")
    return {**options, **{keyword: getattr(args, name) for name, keyword in ENGINE_OPTIONS.items()
                          if getattr(args, name) is not None}}


def run(args):
    """Build the pile, write it, print a one-line summary; return 0."""
    from rodsim.files import ensure_output_file
    from rodsim.pile import build_pile, write_pile

    ensure_output_file(args.out)
    if args.engine == "rigid":
        pile = _build_rigid(args)
        work = f"{pile.meta['steps']} steps"
    else:
        pile = build_pile(args.alpha, args.seed, **engine_options(args, pile_options(args)),
                          progress=not args.no_progress)
        work = f"{pile.meta['attempted_moves']} moves attempted"
    write_pile(pile, args.out)
    meta = pile.meta
    print(f"{args.out}: {meta['rods']} rods, box {meta['box_width']:g} D wide, {work} in {meta['wall_time_s']:.1f} s")
    return 0


def _build_rigid(args):
    """The rigid-body pile of ``args``: the pile options given other than at their defaults, a
    Monte-Carlo option among them refused (:func:`engine_options`)."""
    from rodsim.rigid import build_rigid_pile

    given = {keyword: getattr(args, name) for name, keyword in PILE_OPTIONS.items()
             if getattr(args, name) is not None and getattr(args, name) != args.pile_defaults[name]}
    options = engine_options(args, given)
    options.pop("engine")
    return build_rigid_pile(args.alpha, args.seed, **options, progress=not args.no_progress)
