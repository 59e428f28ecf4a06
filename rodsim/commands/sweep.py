"""``rodsim sweep``: build and measure many piles over a range of aspect ratios, in parallel."""

import argparse
import os

from rodsim.cli_common import add_parallel_options, add_progress_option, print_batch_outcome
from rodsim.commands.pile import add_engine_options, add_pile_options, engine_options, pile_options


DESCRIPTION = """\
Build every pile of an aspect-ratio sweep as an independent task, measure it with
the function --measure names (default rodvision.measures:measure_simulated), and write
the piles, their measures and a summary under --out:

  OUT/alpha_0010/pile_00/pile.csv, pile.json, measures/, done.json
  OUT/sweep.json    root seed, parameters, status of every pile
  OUT/summary.csv   one row per pile (alpha, pile, seed, status, times, measures)

By default the piles are built on a local Dask cluster with one worker per core;
--jobs 1 builds them one after the other in this process, and --scheduler (or the
DASK_SCHEDULER_ADDRESS variable) sends the same tasks to an existing Dask cluster
whose workers see the --out folder. Seeds are spawned from one root seed, so a sweep
is reproducible whatever the number of workers.

The sweep is resumable: run the same command again and piles already done are kept,
so a killed sweep picks up where it stopped. A failed pile is reported and the others
go on; the exit code is then 1.
"""

EPILOG = """\
example (the paper's sweep: 7 aspect ratios x 5 piles):
  rodsim sweep --alpha 10,20,50,100,200,500,1000 --piles 5 --seed 1 --out sweep/
"""


def add_parser(subparsers):
    """Add the ``sweep`` subcommand."""
    parser = subparsers.add_parser(
        "sweep", help="build and measure piles over a range of aspect ratios (resumable, parallel)",
        description=DESCRIPTION, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_batch_options(parser, "sweep", "10,20,50", 5, "piles per aspect ratio")
    parser.set_defaults(func=run)


def add_batch_options(parser, folder, alpha_example, piles_default, piles_help):
    """The options of a batch of piles (``rodsim sweep``, ``rodsim study``): aspect ratios, piles,
    output folder, root seed, workers, measuring step, progress, and the pile options."""
    parser.add_argument("--alpha", required=True, type=alpha_list, metavar="A,B,...",
                        help=f"comma-separated aspect ratios L/D, e.g. {alpha_example}")
    parser.add_argument("--piles", type=int, default=piles_default, metavar="N",
                        help=f"{piles_help} (default {piles_default})")
    parser.add_argument("--out", required=True, metavar="DIR", help=f"{folder} folder (created; reused to resume)")
    parser.add_argument("--seed", type=int, default=None, metavar="ROOT",
                        help="root seed of all piles (default: the folder's previous one, else random and recorded)")
    add_parallel_options(parser, all_cores=True)
    add_measure_option(parser)
    add_progress_option(parser)
    piles = parser.add_argument_group("pile options (the same for every pile, as in `rodsim pile`; default: its defaults)")
    add_pile_options(piles, defaults_for_sweep=True)
    add_engine_options(piles, defaults_for_sweep=True)


def batch_pile_options(args):
    """The pile options of a batch command: those given, with the engine's
    (:func:`rodsim.commands.pile.engine_options`)."""
    return engine_options(args, pile_options(args))


def add_measure_option(parser):
    """Add ``--measure MODULE:FUNCTION``, the measuring step of every pile (also ``rodsim study``'s);
    None when not given (:func:`measure_of`)."""
    parser.add_argument("--measure", default=None, metavar="MODULE:FUNCTION",
                        help="function(table, meta) that measures each pile and returns its measures "
                             "(default rodvision.measures:measure_simulated)")


def measure_of(args):
    """``--measure``, or :data:`rodsim.sweep.DEFAULT_MEASURE` when it is not given."""
    from rodsim.sweep import DEFAULT_MEASURE

    return args.measure or DEFAULT_MEASURE


def jobs_of(args):
    """``--jobs``, or this machine's cores when it is not given."""
    return args.jobs if args.jobs is not None else len(os.sched_getaffinity(0))


def run(args):
    """Run the sweep; return 0 if every pile is done, 1 if any failed."""
    from rodsim.files import ensure_output_folder
    from rodsim.sweep import SUMMARY_FILE, run_sweep

    options = batch_pile_options(args)
    ensure_output_folder(args.out)
    summary = run_sweep(args.out, args.alpha, args.piles, args.seed, pile_options=options,
                        measure=measure_of(args), jobs=jobs_of(args), scheduler=args.scheduler,
                        progress=not args.no_progress)
    return report_outcome("rodsim sweep", summary, os.path.join(args.out, SUMMARY_FILE))


def report_outcome(prog, summary, summary_path):
    """End a batch of piles as every batch command ends (:func:`rodsim.cli_common.print_batch_outcome`):
    the piles built, kept and failed, one line each failure; 1 if any failed, else 0."""
    counts = summary["status"].value_counts()
    print_batch_outcome(
        prog,
        f"{len(summary)} piles: {counts.get('done', 0)} built, {counts.get('skipped', 0)} already done, "
        f"{counts.get('failed', 0)} failed; summary in {summary_path}",
        summary.loc[summary["status"] == "failed", "error"])
    return 1 if counts.get("failed", 0) else 0


def alpha_list(text):
    """Parse ``10,20,50`` into a list of floats."""
    try:
        return [float(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a comma-separated list of numbers: {text!r}") from None
