"""Running the Alembic migrations programmatically (from an installed package too)."""

from __future__ import annotations

from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Engine

import migrations
import server.models  # noqa: F401  (registers every table on the metadata)
from server.db.base import Base

# ``__path__`` rather than ``__file__``: it works for a regular and an editable install alike.
ALEMBIC_INI = Path(next(iter(migrations.__path__))) / "alembic.ini"


def _config(engine: Engine, connection: object) -> Config:
    config = Config(str(ALEMBIC_INI))
    config.set_main_option("sqlalchemy.url", engine.url.render_as_string(hide_password=False))
    config.attributes["connection"] = connection
    config.attributes["target_metadata"] = Base.metadata
    return config


def upgrade(engine: Engine, revision: str = "head") -> None:
    """Migrate the database of ``engine`` up to ``revision``."""
    with engine.begin() as connection:
        command.upgrade(_config(engine, connection), revision)


def downgrade(engine: Engine, revision: str = "base") -> None:
    """Migrate the database of ``engine`` down to ``revision`` (``base``: empty)."""
    with engine.begin() as connection:
        command.downgrade(_config(engine, connection), revision)


def current_revision(engine: Engine) -> str | None:
    """The revision the database is at (None: never migrated)."""
    with engine.connect() as connection:
        return MigrationContext.configure(connection).get_current_revision()


def head_revision() -> str:
    """The newest revision shipped."""
    with_script = ScriptDirectory.from_config(Config(str(ALEMBIC_INI)))
    return with_script.get_current_head() or ""
