"""Subcommands of ``rodvision``: one module each (see :mod:`rodsim.cli_common`)."""
