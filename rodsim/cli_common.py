"""The command-line frame shared by ``rodsim`` and ``rodvision``.

Each subcommand is a module in the package's ``commands`` folder with two names:
``add_parser(subparsers)``, which adds its argparse parser and sets ``run`` as the parser's
default ``func``, and ``run(args)``, which returns the exit code. Heavy imports belong inside
``run`` so that ``--help`` stays quick.

The options that several commands share are added by the functions here, so that they are
spelled, defaulted and explained alike everywhere (see ``docs/cli.md``):
:func:`add_progress_option` (``--no-progress``), :func:`add_parallel_options` (``--jobs``,
``--scheduler``); a batch command ends with :func:`print_batch_outcome`.
"""

import argparse
import importlib
import pkgutil
import sys

from rodsim.errors import InputError


def run_cli(prog, description, commands_package, argv=None):
    """Parse ``argv``, run the chosen subcommand and turn :class:`InputError` into one line.

    Returns
    -------
    int
        The exit code: the subcommand's, or 2 for bad input.
    """
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    package = importlib.import_module(commands_package)
    for module_info in sorted(pkgutil.iter_modules(package.__path__), key=lambda m: m.name):
        importlib.import_module(f"{commands_package}.{module_info.name}").add_parser(subparsers)
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130


def add_progress_option(parser):
    """Add ``--no-progress``, the one switch that turns off a command's progress bars."""
    parser.add_argument("--no-progress", action="store_true", help="no progress bars (they go to stderr)")


def add_parallel_options(parser, *, all_cores=False):
    """Add ``--jobs N`` and ``--scheduler ADDR`` (where a batch's tasks run, :func:`rodsim.tasks.map_tasks`).

    Parameters
    ----------
    all_cores : bool
        The default of ``--jobs`` is every core this process may use (``args.jobs`` is then None
        when not given) instead of 1.
    """
    default = "this machine's cores; 1: serial" if all_cores else "1: serial"
    parser.add_argument("--jobs", type=int, default=None if all_cores else 1, metavar="N",
                        help=f"worker processes of a local Dask cluster (default: {default}, in this process)")
    parser.add_argument("--scheduler", default=None, metavar="ADDR",
                        help="an existing Dask scheduler, e.g. tcp://host:8786 (default: $DASK_SCHEDULER_ADDRESS)")


def print_batch_outcome(prog, summary_line, failures):
    """End a batch command: its summary line on stdout, then one line per failed item on stderr.

    Parameters
    ----------
    prog : str
        The command, e.g. ``"rodvision analyze"``.
    summary_line : str
        Counts and where the summary file is.
    failures : iterable of str
        The one-line reason of each failed item (:func:`rodsim.tasks.failure_reason`).
    """
    print(summary_line)
    for reason in failures:
        print(f"{prog}: failed: {reason}", file=sys.stderr)


def _version():
    from rodsim import __version__

    return __version__
