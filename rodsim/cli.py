"""``rodsim``: build rod piles, render photos of them, sweep aspect ratios."""

import sys

from rodsim.cli_common import run_cli


def main(argv=None):
    """Entry point of the ``rodsim`` command."""
    sys.exit(run_cli("rodsim", __doc__.split(": ", 1)[1], "rodsim.commands", argv))
