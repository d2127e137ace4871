"""SQLite as configured: WAL, busy timeout, BEGIN IMMEDIATE writers, synchronous levels,
concurrent writers without 'database is locked', and commits that survive kill -9."""

from __future__ import annotations

import signal
import sqlite3
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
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
