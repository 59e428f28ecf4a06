"""``rodvision report``: the paper's figures and numbers, with our experiment and simulation."""

import argparse

from rodsim.cli_common import add_parallel_options, add_progress_option

DESCRIPTION = """\
Measure every rod table of an experiment (the output folder of `rodvision analyze`:
one P.rods.csv per photo) and of a simulation (the folder of `rodsim sweep`), and
write, into --out:

  report.html      one self-contained page (opens offline): what was run, the table of
                   every number the paper quotes beside ours (with uncertainty and a
                   verdict), and the paper's figures redrawn with our data
  figN_*.png/.pdf  each figure
  comparison.csv   the table, for other tools

Either input may be left out; the report then shows what there is and says what is
missing. With --study (the folder of `rodsim study`) it also draws each measure against
alpha per knob setting with 95 % intervals (study_KNOB.png/.pdf) and the table of each
knob's effect. Reference: Stokely, Diacou & Franklin, Phys. Rev. E 67, 051302 (2003).
"""

EPILOG = """\
example:
  rodvision analyze sample_images/*.png --out results/
  rodsim sweep --alpha 10,20 --piles 2 --seed 1 --out sweep/
  rodvision report --experiment results/ --simulation sweep/ --out report/
"""


def add_parser(subparsers):
    """Add the ``report`` subcommand."""
    parser = subparsers.add_parser(
        "report", help="write the simulation-versus-experiment report (HTML, figures, table)",
        description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--experiment", metavar="DIR", help="results folder of `rodvision analyze`")
    parser.add_argument("--simulation", metavar="DIR", help="sweep folder of `rodsim sweep`")
    parser.add_argument("--study", metavar="DIR", help="study folder of `rodsim study`")
    parser.add_argument("--out", required=True, metavar="DIR", help="report folder (created)")
    add_parallel_options(parser)
    add_progress_option(parser)
    parser.set_defaults(func=run)


def run(args):
    """Build the report and print where it is; return 0."""
    from rodsim.errors import InputError
    from rodsim.files import ensure_output_folder
    from rodvision.report import build_report

    if args.experiment is None and args.simulation is None and args.study is None:
        raise InputError("give --experiment DIR, --simulation DIR, --study DIR or several")
    ensure_output_folder(args.out)
    report_path = build_report(args.experiment, args.simulation, args.out, study_dir=args.study, jobs=args.jobs,
                               scheduler=args.scheduler, progress=not args.no_progress)
    print(f"report: {report_path}")
    return 0
