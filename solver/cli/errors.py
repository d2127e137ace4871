"""The one error type of the `exo` command line.

It lives in the solver, the lowest package, so that every package's subcommands (solver,
hardware, server) raise the same type without importing upward; `server.cli.main` prints it
without a traceback and exits 2.
"""


class CommandError(Exception):
    """A command failed for a reason the user can act on; printed without a traceback."""
