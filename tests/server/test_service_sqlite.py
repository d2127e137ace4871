"""SQLite as configured: WAL, busy timeout, BEGIN IMMEDIATE writers, synchronous levels,
concurrent writers without 'database is locked', and commits that survive kill -9."""

from __future__ import annotations

import signal
import sqlite3
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from fresh_loop import run_in_fresh_loop
from service_harness import HERE
from sqlalchemy import func, select, text

from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.models import LoginFailure
from server.settings import Settings

WRITER = str(HERE / "service_writer.py")


@pytest.fixture
def db(tmp_path: Path) -> Iterator[Database]:
    database = Database(make_engine(Settings(data_dir=tmp_path, sqlite_busy_timeout_ms=7000)))
    upgrade(database.engine)
    yield database
    database.dispose()


def _file(db: Database) -> str:
    return db.engine.url.database


@pytest.mark.parametrize("kind, synchronous", [("read", 1), ("write", 1), ("durable", 2)])
def test_pragmas_per_transaction_kind(db: Database, kind: str, synchronous: int) -> None:
    with db.session(kind) as session:  # type: ignore[arg-type]
        assert session.execute(text("PRAGMA journal_mode")).scalar() == "wal"
        assert session.execute(text("PRAGMA busy_timeout")).scalar() == 7000
        assert session.execute(text("PRAGMA synchronous")).scalar() == synchronous  # 2 = FULL


def test_writers_take_the_write_lock_at_begin(db: Database) -> None:
    with db.session("write") as session:
        session.execute(text("SELECT 1"))  # no write yet: BEGIN IMMEDIATE already locked
        other = sqlite3.connect(_file(db), timeout=0, isolation_level=None)
        with pytest.raises(sqlite3.OperationalError, match="locked"):
            other.execute("BEGIN IMMEDIATE")
        other.close()
    with db.session("read") as session:
        session.execute(text("SELECT 1"))  # a reader's deferred BEGIN takes no write lock
        other = sqlite3.connect(_file(db), timeout=0, isolation_level=None)
        other.execute("BEGIN IMMEDIATE")
        other.execute("ROLLBACK")
        other.close()


def _writers(data_dir: Path, n: int, count: int, kind: str) -> list[subprocess.Popen[str]]:
    return [
        subprocess.Popen(
            [sys.executable, WRITER, str(data_dir), str(count), kind],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(n)
    ]


@pytest.mark.slow
def test_concurrent_writer_processes_never_see_database_is_locked(
    db: Database, tmp_path: Path
) -> None:
    writers = _writers(tmp_path, 4, 100, "write") + _writers(tmp_path, 2, 50, "durable")
    outputs = [w.communicate(timeout=120) for w in writers]
    assert [w.returncode for w in writers] == [0] * 6, [err for _, err in outputs]
    assert not any("locked" in err for _, err in outputs)
    with db.session() as session:
        assert session.scalar(select(func.count()).select_from(LoginFailure)) == 500


@pytest.mark.slow
def test_acknowledged_commits_survive_kill_9(db: Database, tmp_path: Path) -> None:
    acknowledged: set[int] = set()
    for _ in range(3):
        writers = _writers(tmp_path, 2, 100_000, "durable")
        first = [writer.stdout.readline() for writer in writers]  # both are writing now
        time.sleep(0.3)
        for writer in writers:
            writer.send_signal(signal.SIGKILL)
        for writer, line in zip(writers, first, strict=True):
            out, _ = writer.communicate(timeout=20)
            out = line + out
            acknowledged |= {
                int(line.split()[1]) for line in out.splitlines() if line.startswith("ack")
            }
    check = sqlite3.connect(_file(db))
    assert check.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    stored = {row for (row,) in check.execute("SELECT id FROM login_failures")}
    check.close()
    assert acknowledged and acknowledged <= stored


def test_a_pooled_connection_takes_each_transactions_synchronous_level(db: Database) -> None:
    """The pragma is only sent when the level changes: a connection the pool hands from a
    durable transaction to a read (and back) must still carry each one's level."""
    levels = []
    for kind in ("read", "durable", "read", "write", "durable", "durable", "read"):
        with db.transaction(kind) as session:  # type: ignore[arg-type]
            levels.append(session.execute(text("PRAGMA synchronous")).scalar())
    assert db.engine.pool.checkedin() == 1  # one connection served all seven
    assert levels == [1, 2, 1, 1, 2, 2, 1]


def test_writers_of_one_process_queue_on_its_lock_not_on_sqlite(tmp_path: Path) -> None:
    """With no busy timeout at all, a second writer of the same process waits for the first
    (on the process's writer lock) instead of failing with 'database is locked'."""
    database = Database(make_engine(Settings(data_dir=tmp_path, sqlite_busy_timeout_ms=0)))
    upgrade(database.engine)
    first_in, order = threading.Event(), []

    def second() -> None:
        first_in.wait(5)
        with database.transaction("write") as session:
            order.append("second")
            session.add(LoginFailure(username="second"))

    thread = threading.Thread(target=second)
    thread.start()
    try:
        with database.transaction("write") as session:
            session.add(LoginFailure(username="first"))
            session.flush()
            first_in.set()
            time.sleep(0.2)  # the second writer is waiting now
            order.append("first")
        thread.join(5)
        assert order == ["first", "second"]
        with database.transaction("read") as session:
            assert session.scalar(select(func.count()).select_from(LoginFailure)) == 2
        other = sqlite3.connect(_file(database), timeout=0, isolation_level=None)
        try:  # another process's writer is not queued: it still meets SQLite's lock
            with database.transaction("write") as session:
                session.execute(text("SELECT 1"))
                with pytest.raises(sqlite3.OperationalError, match="locked"):
                    other.execute("BEGIN IMMEDIATE")
        finally:
            other.close()
    finally:
        thread.join(5)
        database.dispose()


def test_the_pool_outnumbers_the_thread_pool(db: Database) -> None:
    """Reads on the event loop must never wait for a connection: every thread of the API's
    pool may hold one at once, and one more must be left for the loop."""
    import anyio.to_thread

    async def tokens() -> float:
        return anyio.to_thread.current_default_thread_limiter().total_tokens

    limit = run_in_fresh_loop(tokens())
    assert db.engine.pool.size() + db.engine.pool._max_overflow > limit
