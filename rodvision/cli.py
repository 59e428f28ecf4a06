"""``rodvision``: find rods in photos, measure piles, report against simulation."""

import sys

from rodsim.cli_common import run_cli


def main(argv=None):
    """Entry point of the ``rodvision`` command."""
    sys.exit(run_cli("rodvision", __doc__.split(": ", 1)[1], "rodvision.commands", argv))
