"""``rodvision measure``: every pile measure of a rod table, written to a folder."""

from rodsim.cli_common import add_progress_option

DESCRIPTION = """\
Measure a pile from its rod table (a simulated pile.csv or the rods.csv found in a photo):
packing fraction, order Q and P(theta), Q_h(h), the orientational correlation Q~(r) with its
analytic reference, contacts, number density against the random contact model, voids and the
power-law fit of their areas. Writes OUT/measures.json (every figure and parameter) and one CSV
per curve (angle_distribution, order_vs_height, orientational_correlation, void_distribution,
contact_distribution) plus voids.csv. The box width and rod shape come from the pile's JSON
beside the table (pile.csv -> pile.json) unless given here.

example:  rodvision measure pile.csv --out measures/ --gap-tol-d 0.05
"""


def add_parser(subparsers):
    """Add the ``measure`` subcommand."""
    import argparse

    parser = subparsers.add_parser(
        "measure", help="pile measures of a rod table", description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("table", metavar="TABLE.csv", help="rod table CSV (x, y, angle_deg, length, diameter in D)")
    parser.add_argument("--out", required=True, metavar="DIR", help="output folder (created if needed)")
    parser.add_argument("--gap-tol-d", type=float, default=None, metavar="D",
                        help="contact and void gap tolerance in D (default 0.05, or 2 pixels for a table from a photo)")
    parser.add_argument("--box-width-d", type=float, default=None, metavar="W",
                        help="box width in D (default: box_width of the pile's JSON, else the rods' extent)")
    parser.add_argument("--shape", choices=("rectangle", "spherocylinder"), default=None,
                        help="rod outline (default: shape of the pile's JSON, else rectangle)")
    parser.add_argument("--margin-l", type=float, default=1.0, metavar="L",
                        help="bulk window margin from walls, floor and free surface, in rod lengths (default 1)")
    parser.add_argument("--bootstrap", type=int, default=200, metavar="N",
                        help="bootstrap samples for the void power-law p-value (default 200; 0 skips it)")
    parser.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the bootstrap (default 0)")
    add_progress_option(parser)
    parser.set_defaults(func=run)


def run(args):
    """Measure the table and write the outputs; return the exit code."""
    from pathlib import Path

    from rodsim.files import ensure_output_folder
    from rodsim.rodtable import pile_cell, read_pile_meta, read_rod_table
    from rodvision.measures import measure_pile

    ensure_output_folder(args.out)
    table = read_rod_table(args.table)
    box_width_d, shape = pile_cell(read_pile_meta(args.table), source=Path(args.table).with_suffix(".json"))
    box_width_d = args.box_width_d if args.box_width_d is not None else box_width_d
    shape = args.shape or shape
    measures = measure_pile(
        table, box_width_d=box_width_d, gap_tol_d=args.gap_tol_d, shape=shape, margin_L=args.margin_l,
        n_bootstrap=args.bootstrap, seed=args.seed, progress=not args.no_progress,
    )
    measures.scalars["source"] = str(args.table)
    written = measures.write(args.out)
    s = measures.scalars
    print(f"{args.table}: {s['n_rods']} rods, phi = {s['packing_fraction']:.3f}, Q = {s['Q']:.3f}, "
          f"<c> = {s['contact_number']:.2f}, {s['void_count']} voids, beta = {s['void_exponent']:.2f}"
          f" -> {len(written)} files in {args.out}")
    return 0
