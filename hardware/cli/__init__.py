"""Subcommands of the ``exo`` command line that the hardware package provides."""
