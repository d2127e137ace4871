"""The one error type of the command line."""


class CommandError(Exception):
    """A command failed for a reason the user can act on; printed without a traceback."""
