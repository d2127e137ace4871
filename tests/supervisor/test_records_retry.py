"""The supervisor's recorder keeps a record that meets a busy database: with another
process's write lock held past SQLite's busy timeout, :func:`server.supervisor.records.persist`
tries again and the audit entry lands once, as it does after a lost PostgreSQL connection; a
lock held past every attempt, or another error, is logged and the recorder goes on; on
shutdown the recorder's drain is bounded and what it leaves is logged."""

from __future__ import annotations

import logging
import re
import sqlite3
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import psycopg
import pytest
from service_harness import allow_connections, postgres_database, require_postgres
from sqlalchemy import event, func, select

from hardware.supervisor.settings import RobotConfiguration
from server.cli.supervisor import SHUTDOWN_STOP_S
from server.cli.worker_supervisor import WORKER_STOP_TIMEOUT_S
from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.models import AuditEntry
from server.settings import Settings
from server.supervisor import records
from server.supervisor.process import RECORDER_DRAIN_S, SupervisorProcess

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


@pytest.fixture
def pg_db(tmp_path: Path) -> Iterator[tuple[Database, str]]:
    """A migrated database on the real PostgreSQL and its psycopg DSN."""
    require_postgres()
    with postgres_database() as url:
        database = Database(make_engine(Settings(data_dir=tmp_path, database_url=url)))
        upgrade(database.engine)
        yield database, url.replace("postgresql+psycopg://", "postgresql://")
        database.dispose()


def _persist_losing_the_link(
    pg_db: tuple[Database, str], at: str, action: str
) -> tuple[bool, list[int]]:
    """``records.persist`` of an audit entry ``action`` while the first transaction's server
    process is terminated from another connection (a restart, a dropped link) at its
    ``at`` event: ``begin`` (before its first statement) or ``commit``; whether it was
    written, and the terminated pids."""
    database, dsn = pg_db
    terminated: list[int] = []

    def terminate_the_first(connection: Any) -> None:
        if not terminated:
            pid = connection.exec_driver_sql("SELECT pg_backend_pid()").scalar()
            with psycopg.connect(dsn, autocommit=True) as admin:
                admin.execute("SELECT pg_terminate_backend(%s)", (pid,))
            terminated.append(pid)

    event.listen(database.engine, at, terminate_the_first)
    try:
        written = records.persist(
            f"supervisor event {action}", lambda: _transition(database, action), pause_s=0.05
        )
    finally:
        event.remove(database.engine, at, terminate_the_first)
    return written, terminated


@pytest.mark.postgres
def test_a_record_whose_connection_is_lost_lands_at_the_next_attempt(
    pg_db: tuple[Database, str], caplog: pytest.LogCaptureFixture
) -> None:
    """Terminated under a record's transaction, before the commit: the attempt fails and
    the next one runs on a new connection."""
    with caplog.at_level(logging.WARNING, logger=records.__name__):
        written, terminated = _persist_losing_the_link(pg_db, "begin", "supervisor.t3")
    assert written and len(terminated) == 1
    assert _entries(pg_db[0], "supervisor.t3") == 1
    assert "the database is out of reach (attempt 1 of 3)" in caplog.text


@pytest.mark.postgres
def test_a_connection_lost_at_the_commit_is_not_written_again(
    pg_db: tuple[Database, str], caplog: pytest.LogCaptureFixture
) -> None:
    """The commit may have landed before the connection went: another attempt could write
    the record twice, so it is logged as perhaps written, and not tried again."""
    with caplog.at_level(logging.WARNING, logger=records.__name__):
        written, terminated = _persist_losing_the_link(pg_db, "commit", "supervisor.t4")
    assert not written and len(terminated) == 1
    assert "supervisor event supervisor.t4 may not have been written" in caplog.text
    assert "attempt 1 of 3" not in caplog.text
    assert _entries(pg_db[0], "supervisor.t4") == 0  # here it had not landed (one attempt)


def _persist_until(
    database: Database, action: str, until: threading.Event, caplog: pytest.LogCaptureFixture
) -> tuple[bool, float]:
    """``records.persist`` of an audit entry ``action`` with ``until``: whether it was
    written, and how long it took [s]."""
    started = time.monotonic()
    with caplog.at_level(logging.WARNING, logger=records.__name__):
        written = records.persist(
            f"supervisor event {action}", lambda: _transition(database, action), until=until
        )
    return written, time.monotonic() - started


@pytest.mark.postgres
def test_the_recorder_s_record_outlasts_a_database_away_longer_than_the_bounded_attempts(
    pg_db: tuple[Database, str], caplog: pytest.LogCaptureFixture
) -> None:
    """With ``until`` (the recorder's), a database that refuses every connection for 4 s,
    past the 3 s that RECORD_ATTEMPTS attempts wait, loses nothing: the record lands once
    when it is back. Set while the database is away, ``until`` ends the attempts at once."""
    database, dsn = pg_db
    bounded_s = sum(records.RECORD_RETRY_PAUSE_S * n for n in range(1, records.RECORD_ATTEMPTS))
    away_s = bounded_s + 1.0
    allow_connections(dsn, allowed=False)
    back = threading.Timer(away_s, allow_connections, (dsn, True))
    back.start()
    stopping = threading.Event()
    safety = threading.Timer(60.0, stopping.set)  # a database that never came back ends it
    safety.start()
    try:
        written, took_s = _persist_until(database, "supervisor.t5", stopping, caplog)
    finally:
        back.join(30)
        safety.cancel()
        allow_connections(dsn, allowed=True)
    assert written and took_s >= away_s, took_s
    assert _entries(database, "supervisor.t5") == 1
    assert re.search(r"out of reach \(attempt 1, \d+ s; trying until it is written\)", caplog.text)
    assert re.search(r"supervisor event supervisor.t5 written at attempt \d+", caplog.text)

    caplog.clear()
    stopping.clear()
    allow_connections(dsn, allowed=False)
    threading.Timer(0.5, stopping.set).start()
    try:
        written, took_s = _persist_until(database, "supervisor.t6", stopping, caplog)
    finally:
        allow_connections(dsn, allowed=True)
    assert not written and took_s < 1.5, took_s
    stopped = "supervisor.t6 not written: the recorder was stopped while the database was out"
    assert stopped in caplog.text
    assert _entries(database, "supervisor.t6") == 0


def test_the_recorder_s_drain_fits_the_shutdown_and_says_what_it_leaves(
    db: Database, tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    assert SHUTDOWN_STOP_S + RECORDER_DRAIN_S < WORKER_STOP_TIMEOUT_S  # before exo up's SIGKILL
    process = SupervisorProcess(db, tmp_path, RobotConfiguration.default())
    holder = _hold_write_lock(tmp_path / "exo.sqlite", 1.2)
    for n in range(3):  # lifecycle events the loop handed off, behind a held write lock
        process.supervisor.events.put({"kind": f"test{n}", "session_id": None, "actor": "t"})
    with caplog.at_level(logging.WARNING):
        started = time.monotonic()
        process.close(drain_s=0.3)
        took_s = time.monotonic() - started
    holder.join(10)
    process._writer.join(10)  # it ends on its own; the database must outlive it
    assert took_s < 5.0, took_s
    lost = re.search(r"(\d+) log batches and (\d+) supervisor events not written", caplog.text)
    assert lost is not None, caplog.text
    assert lost[1] == "0" and 1 <= int(lost[2]) <= 3
    # given up on, the recorder took no further record once the lock was free
    assert process.supervisor.events.qsize() == int(lost[2])
