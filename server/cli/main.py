"""Root of the `exo` command line.

Each subcommand lives in its own module exposing ``register(subparsers)``; the module adds
its parser and sets ``handler`` (a callable ``(args) -> int``) as a default.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from hardware.cli import can
from server.cli import audit, migrate, supervisor, up, user, worker
from solver.cli import feasibility, hybrid, model, solve
from solver.cli.errors import CommandError

# Every package plugs its subcommands in here, in the order `exo --help` lists them; imports
# run one way (server -> hardware -> solver), so the root lives in the server.
COMMAND_MODULES = (
    model,
    solve,
    feasibility,
    hybrid,
    can,
    up,
    worker,
    supervisor,
    user,
    migrate,
    audit,
)


def build_parser() -> argparse.ArgumentParser:
    """Build the root parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="exo", description="Recupera-Reha exoskeleton control stack."
    )
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module in COMMAND_MODULES:
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Parse ``argv`` and run the chosen subcommand; return the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args) or 0)
    except CommandError as error:
        print(f"exo {args.command}: error: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader (e.g. `| head`) went away: stop quietly, as POSIX tools do.
        sys.stderr.close()
        return 141
