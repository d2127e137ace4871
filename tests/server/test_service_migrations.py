"""Alembic: upgrade from an empty database matches the models; downgrade empties it."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from service_harness import postgres_database, require_postgres
from sqlalchemy import Engine, inspect

from server.db.base import Base
from server.db.engine import make_engine
from server.db.migrate import current_revision, downgrade, head_revision, upgrade
from server.settings import Settings

TABLES = {
    "users",
    "auth_sessions",
    "login_failures",
    "patients",
    "patient_therapists",
    "motion_requests",
    "jobs",
    "trajectories",
    "approvals",
    "sessions",
    "session_logs",
    "audit_log",
}


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def empty_engine(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Engine]:
    """An engine on an empty database."""
    if request.param == "postgres":
        require_postgres()
        with postgres_database() as url:
            engine = make_engine(Settings(data_dir=tmp_path, database_url=url))
            yield engine
            engine.dispose()
    else:
        engine = make_engine(Settings(data_dir=tmp_path))
        yield engine
        engine.dispose()


def _tables(engine: Engine) -> set[str]:
    return set(inspect(engine).get_table_names()) - {"alembic_version"}


def test_upgrade_from_empty_matches_the_models_and_downgrade_removes_all(
    empty_engine: Engine,
) -> None:
    assert current_revision(empty_engine) is None
    upgrade(empty_engine)
    assert current_revision(empty_engine) == head_revision()
    assert _tables(empty_engine) == TABLES == set(Base.metadata.tables)
    with empty_engine.connect() as connection:
        differences = compare_metadata(MigrationContext.configure(connection), Base.metadata)
    assert differences == []

    downgrade(empty_engine)
    assert current_revision(empty_engine) is None
    assert _tables(empty_engine) == set()

    upgrade(empty_engine)  # and up again: the downgrade left nothing behind (enum types...)
    assert _tables(empty_engine) == TABLES


def test_upgrade_twice_is_a_no_op(empty_engine: Engine) -> None:
    upgrade(empty_engine)
    upgrade(empty_engine)
    assert current_revision(empty_engine) == head_revision()
