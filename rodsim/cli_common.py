"""The command-line frame shared by ``rodsim`` and ``rodvision``.

Each subcommand is a module in the package's ``commands`` folder with two names:
``add_parser(subparsers)``, which adds its argparse parser and sets ``run`` as the parser's
default ``func``, and ``run(args)``, which returns the exit code. Heavy imports belong inside
``run`` so that ``--help`` stays quick.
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


def _version():
    from rodsim import __version__

    return __version__
