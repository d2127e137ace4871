"""Alembic environment: runs on the connection handed in by :mod:`server.db.migrate`.

Migrations import nothing from the service (a revision must not change when the models do):
the runner hands in the connection and the models' metadata (for autogenerate).
"""

from __future__ import annotations

from alembic import context
from sqlalchemy import Connection


def _run(connection: Connection) -> None:
    context.configure(
        connection=connection,
        target_metadata=context.config.attributes.get("target_metadata"),
        render_as_batch=connection.dialect.name == "sqlite",
        compare_type=True,
    )
    with context.begin_transaction():
        context.run_migrations()


connection = context.config.attributes.get("connection")
if connection is None:
    raise RuntimeError("run migrations through server.db.migrate (exo migrate / exo up)")
_run(connection)
