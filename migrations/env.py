"""Alembic environment: runs on the connection handed in by :mod:`server.db.migrate`."""

from __future__ import annotations

from alembic import context
from sqlalchemy import Connection

import server.models  # noqa: F401  (registers every table on the metadata)
from server.db.base import Base


def _run(connection: Connection) -> None:
    context.configure(
        connection=connection,
        target_metadata=Base.metadata,
        render_as_batch=connection.dialect.name == "sqlite",
        compare_type=True,
    )
    with context.begin_transaction():
        context.run_migrations()


connection = context.config.attributes.get("connection")
if connection is None:
    raise RuntimeError("run migrations through server.db.migrate (exo migrate / exo up)")
_run(connection)
