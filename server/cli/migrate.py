"""``exo migrate``: bring the database to a revision (default: the newest)."""

from __future__ import annotations

import argparse

from server.cli.options import add_data_dir, load_settings
from server.db.engine import make_engine
from server.db.migrate import current_revision, downgrade, upgrade


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``migrate`` subcommand."""
    parser = subparsers.add_parser("migrate", help="upgrade or downgrade the database schema")
    add_data_dir(parser)
    parser.add_argument("--to", default="head", help="target revision ('base' empties it)")
    parser.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    """Migrate and print the revision reached."""
    engine = make_engine(load_settings(args))
    if args.to == "base" or (args.to.startswith("-")):
        downgrade(engine, args.to)
    else:
        upgrade(engine, args.to)
    print(f"database at revision {current_revision(engine) or 'base'}")
    return 0
