"""``rodsim study``: vary one protocol knob at a time around a preset, over aspect ratios."""

import argparse
import os

from rodsim.commands.sweep import add_batch_options, batch_pile_options, jobs_of, measure_of, report_outcome

DESCRIPTION = """\
A sensitivity study: build and measure the piles of the preset (the baseline) and,
for each --vary KNOB=V1,V2, of the preset with only that knob changed, at every
--alpha, --piles piles each, on the machinery of `rodsim sweep` (a local Dask
cluster, --jobs 1 serial, or --scheduler; resumable: run it again and the piles
done are kept, and knobs, values or alphas may be added). A knob is any keyword of
rodsim.pile.build_pile, passed as it is. Writes under --out:

  OUT/study.json     preset, knobs, alphas, piles, root seed, status of every pile
  OUT/piles.csv      one row per pile: setting, knob, value, alpha, pile, seed, measures
  OUT/summary.csv    per (knob, value, alpha, measure): n, mean, sd, se, 95 % interval
  OUT/effects.csv    each knob value's effect on each measure against the baseline at
                     the same alpha, with its 95 % interval, flagged beyond 2 standard errors
  OUT/baseline/..., OUT/KNOB=VALUE/...   the piles, as in a sweep folder

`rodvision report --study OUT` draws it. A failed pile is reported and the others
go on; the exit code is then 1.
"""

EPILOG = """\
example:
  rodsim study --preset project --vary group_size=10,40 --vary lattice_d=0.5,1 \\
      --alpha 1,2,5,10,20,50,100,1000 --piles 10 --seed 1 --out study/
"""


def add_parser(subparsers):
    """Add the ``study`` subcommand."""
    parser = subparsers.add_parser(
        "study", help="vary one pile-building knob at a time around a preset (resumable, parallel)",
        description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--preset", default="project", metavar="NAME",
                        help="protocol around which the knobs vary (default project: build_pile's defaults)")
    parser.add_argument("--vary", action="append", required=True, type=knob_values, metavar="KNOB=V1,V2",
                        help="a build_pile keyword and its values (numbers or words); repeat for more knobs")
    add_batch_options(parser, "study", "1,2,5,10", 10, "piles per setting and alpha")
    parser.set_defaults(func=run)


def run(args):
    """Run the study; return 0 if every pile is done, 1 if any failed."""
    from rodsim.errors import InputError
    from rodsim.files import ensure_output_folder
    from rodsim.study import PILES_FILE, run_study

    knobs = {}
    for knob, values in args.vary:
        if knob in knobs:
            raise InputError(f"--vary {knob}: given twice")
        knobs[knob] = values
    options = batch_pile_options(args)
    ensure_output_folder(args.out)
    table = run_study(args.out, knobs, args.alpha, args.piles, args.seed, preset=args.preset,
                      base_options=options, measure=measure_of(args), jobs=jobs_of(args),
                      scheduler=args.scheduler, progress=not args.no_progress)
    return report_outcome("rodsim study", table, os.path.join(args.out, PILES_FILE))


def knob_values(text):
    """Parse ``KNOB=V1,V2`` into ``(knob, [values])``: integers, then numbers, else words;
    dashes in the knob read as underscores (``group-size`` is ``group_size``)."""
    knob, equals, values = text.partition("=")
    words = [word.strip() for word in values.split(",") if word.strip()]
    if not equals or not knob.strip() or not words:
        raise argparse.ArgumentTypeError(f"expected KNOB=V1,V2,..., got {text!r}")
    return knob.strip().replace("-", "_"), [_value(word) for word in words]


def _value(word):
    """A knob value from its text: an int, else a float, else the word itself."""
    for kind in (int, float):
        try:
            return kind(word)
        except ValueError:
            pass
    return word
