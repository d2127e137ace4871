"""Options shared by the service's subcommands, and turning them into ``Settings``."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from pydantic import ValidationError

from server.audit.anchor import head_path
from server.audit.chain import anchored
from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.settings import Settings
from solver.cli.errors import CommandError


def log_as(process: str) -> None:
    """INFO and above, stamped with the time, ``process`` and the level (the children of
    ``exo up`` share its terminal); Alembic's two lines per revision check ("Context impl
    SQLiteImpl.", "Will assume non-transactional DDL.") are left out, its warnings kept."""
    logging.basicConfig(
        level=logging.INFO, format=f"%(asctime)s {process} %(levelname)s %(message)s"
    )
    logging.getLogger("alembic").setLevel(logging.WARNING)


def add_data_dir(parser: argparse.ArgumentParser) -> None:
    """Add ``--data-dir DIR`` (default: ``EXO_DATA_DIR`` or ``./data``)."""
    parser.add_argument(
        "--data-dir", type=Path, default=None, help="folder of the database (default: ./data)"
    )


def load_settings(args: argparse.Namespace) -> Settings:
    """Settings from the environment, with ``--data-dir`` taking precedence."""
    overrides = {"data_dir": args.data_dir} if args.data_dir is not None else {}
    try:
        return Settings(**overrides)
    except ValidationError as error:
        raise CommandError(f"invalid settings: {error}") from error


def migrated_database(settings: Settings) -> Database:
    """The database of ``settings``, migrated to the newest revision."""
    engine = make_engine(settings)
    upgrade(engine)
    return anchored(Database(engine), head_path(settings.data_dir))
