"""The supervisor's recorder keeps a record that meets a busy database: with another
process's write lock held past SQLite's busy timeout, :func:`server.supervisor.records.persist`
tries again and the audit entry lands once; a lock held past every attempt, or another
error, is logged and the recorder goes on."""

from __future__ import annotations

import logging
import sqlite3
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import func, select

from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.models import AuditEntry
from server.settings import Settings
from server.supervisor import records

BUSY_TIMEOUT_MS = 200


@pytest.fixture
def db(tmp_path: Path) -> Iterator[Database]:
    database = Database(
        make_engine(Settings(data_dir=tmp_path, sqlite_busy_timeout_ms=BUSY_TIMEOUT_MS))
    )
    upgrade(database.engine)
    yield database
    database.dispose()


def _entries(db: Database, action: str) -> int:
    with db.session("read") as session:
        return session.scalar(select(func.count()).where(AuditEntry.action == action))


def _hold_write_lock(path: Path, seconds: float) -> threading.Thread:
    """Another connection (another process's writer, say) holds the write lock ``seconds``."""
    locked = threading.Event()

    def hold() -> None:
        holder = sqlite3.connect(path, isolation_level=None)
        holder.execute("BEGIN IMMEDIATE")
        locked.set()
        threading.Event().wait(seconds)
        holder.execute("ROLLBACK")
        holder.close()

    thread = threading.Thread(target=hold, daemon=True)
    thread.start()
    assert locked.wait(5)
    return thread


def _transition(db: Database, action: str) -> None:
    records.record_transition(db, None, action, None, {"why": "test"})


def test_a_record_behind_a_lock_held_past_the_busy_timeout_lands_once(
    db: Database, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    holder = _hold_write_lock(tmp_path / "exo.sqlite", 1.5 * BUSY_TIMEOUT_MS / 1000)
    with caplog.at_level(logging.WARNING, logger=records.__name__):
        assert records.persist("supervisor event test", lambda: _transition(db, "supervisor.t1"))
    holder.join(5)
    assert _entries(db, "supervisor.t1") == 1
    assert "the database is busy (attempt 1 of 3)" in caplog.text
    assert "could not be written" not in caplog.text


def test_a_lock_held_past_every_attempt_or_another_error_is_logged_and_lost(
    db: Database, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    holder = _hold_write_lock(tmp_path / "exo.sqlite", 4 * BUSY_TIMEOUT_MS / 1000)
    with caplog.at_level(logging.WARNING, logger=records.__name__):
        written = records.persist(
            "supervisor event lost", lambda: _transition(db, "supervisor.t2"), attempts=2
        )
    holder.join(5)
    assert not written and _entries(db, "supervisor.t2") == 0
    assert "supervisor event lost could not be written" in caplog.text

    def broken() -> None:
        raise ValueError("not a database error")

    caplog.clear()
    with caplog.at_level(logging.WARNING, logger=records.__name__):
        assert not records.persist("a broken record", broken)
    assert "a broken record could not be written" in caplog.text
    assert "busy" not in caplog.text  # tried once: only a busy database is tried again
