"""Subcommands of ``rodsim``: one module each (see :mod:`rodsim.cli_common`)."""
