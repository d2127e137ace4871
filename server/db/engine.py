"""Engine construction: SQLite pragmas and ``BEGIN IMMEDIATE`` writers, or PostgreSQL.

Transactions come in three kinds, chosen by :func:`server.db.transactions`:
``read`` (deferred, never takes the write lock), ``write`` (``BEGIN IMMEDIATE``: the write
lock is taken up front, so two writers never deadlock upgrading a read lock, and waiting
happens inside ``busy_timeout`` instead of failing with ``database is locked``) and
``durable`` (``write`` with ``synchronous=FULL``: used for approvals and the audit trail,
so a commit survives power loss, not only a process crash).
"""

from __future__ import annotations

import sqlite3
from pathlib import Path
from typing import Any, Literal

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import URL, make_url
from sqlalchemy.exc import OperationalError

from server.settings import Settings

TxKind = Literal["read", "write", "durable"]
TX_OPTION = "exo_tx"
# Connections per process: more than the API's thread pool (anyio's 40 threads) can hold at
# once, so that a read on the event loop (deps.get_auth_session, the async routes) never
# waits for a connection, which would stall every request, a stop among them.
POOL_SIZE = 10
POOL_OVERFLOW = 40


def make_engine(settings: Settings) -> Engine:
    """Create the engine for ``settings.resolved_database_url``; create the SQLite folder."""
    url = make_url(settings.resolved_database_url)
    if url.get_backend_name() == "sqlite":
        return _make_sqlite_engine(settings, url.database)
    return _make_postgres_engine(settings, url)


def _make_postgres_engine(settings: Settings, url: URL) -> Engine:
    """PostgreSQL: a connect timeout unless the URL sets one, and read transactions that
    wait at most ``postgres_read_lock_timeout_ms`` for a lock (``SET LOCAL``: it ends with
    the transaction, so writes, migrations and the supervisor's audited records wait on
    their locks as before)."""
    connect_args = {}
    if "connect_timeout" not in url.query:
        connect_args["connect_timeout"] = settings.postgres_connect_timeout_s
    engine = create_engine(
        url,
        pool_pre_ping=True,
        pool_size=POOL_SIZE,
        max_overflow=POOL_OVERFLOW,
        connect_args=connect_args,
    )
    timeout_ms = settings.postgres_read_lock_timeout_ms
    if timeout_ms > 0:
        bound = f"SET LOCAL lock_timeout = '{timeout_ms:d}ms'"

        @event.listens_for(engine, "begin")
        def _on_begin(connection: Any) -> None:
            # only the Database's read sessions: a plain engine connection (migrations)
            # carries no transaction kind
            if connection.get_execution_options().get(TX_OPTION) == "read":
                connection.exec_driver_sql(bound)

    return engine


# PostgreSQL's SQLSTATE of a statement that gave up waiting for a lock (lock_timeout)
_LOCK_NOT_AVAILABLE = "55P03"


def gave_up_on_a_lock(error: OperationalError) -> bool:
    """Whether ``error`` is the database giving up on a lock that another transaction
    holds: SQLite's busy result (its busy timeout ran out, or a write found its read
    snapshot stale) or PostgreSQL's ``lock_timeout``; not a lost connection, a broken
    database or a table locked by the same connection (SQLITE_LOCKED)."""
    original = error.orig
    if isinstance(original, sqlite3.Error):
        return (getattr(original, "sqlite_errorcode", 0) & 0xFF) == sqlite3.SQLITE_BUSY
    return getattr(original, "sqlstate", None) == _LOCK_NOT_AVAILABLE


def _make_sqlite_engine(settings: Settings, database: str | None) -> Engine:
    if not database or database == ":memory:":
        raise ValueError("the service needs an SQLite file, not an in-memory database")
    Path(database).parent.mkdir(parents=True, exist_ok=True)
    engine = create_engine(
        f"sqlite:///{database}",
        connect_args={"timeout": settings.sqlite_busy_timeout_ms / 1000.0},
        pool_size=POOL_SIZE,
        max_overflow=POOL_OVERFLOW,
    )
    busy_timeout_ms = settings.sqlite_busy_timeout_ms

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_connection: Any, _record: Any) -> None:
        # Let SQLAlchemy's "begin" event below emit BEGIN itself (pysqlite's own implicit
        # BEGIN would be deferred and come too late for the IMMEDIATE lock).
        dbapi_connection.isolation_level = None
        cursor = dbapi_connection.cursor()
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute(f"PRAGMA busy_timeout={busy_timeout_ms:d}")
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.close()

    @event.listens_for(engine, "begin")
    def _on_begin(connection: Any) -> None:
        kind: TxKind = connection.get_execution_options().get(TX_OPTION, "read")
        synchronous = "FULL" if kind == "durable" else "NORMAL"
        # The pragma holds per connection: set it only when this transaction needs the other
        # level (connection.info belongs to the pooled DBAPI connection, so it starts empty
        # on a new one).
        if connection.info.get("synchronous") != synchronous:
            connection.exec_driver_sql(f"PRAGMA synchronous={synchronous}")
            connection.info["synchronous"] = synchronous
        connection.exec_driver_sql("BEGIN" if kind == "read" else "BEGIN IMMEDIATE")

    return engine
