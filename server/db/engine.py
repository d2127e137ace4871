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


# PostgreSQL's SQLSTATEs of a transaction that another transaction's locks made fail, so it
# changed nothing and may run again: a lock wait past lock_timeout, a deadlock (PostgreSQL
# aborts one of its transactions), a serialization failure
_DEADLOCK_DETECTED = "40P01"
_LOCK_GIVE_UPS = frozenset({"55P03", _DEADLOCK_DETECTED, "40001"})
# ... and of a server that cannot serve: shutting down, not started yet, the database missing,
# out of connections, the disk full (not 53200, out of memory, which a statement can cause)
_SERVER_GONE = frozenset({"57P01", "57P02", "57P03", "3D000", "53100", "53300"})
# SQLite's primary result codes of a database file that cannot be used: not openable, an I/O
# error, the disk full
_SQLITE_BROKEN_FILE = frozenset(
    {sqlite3.SQLITE_CANTOPEN, sqlite3.SQLITE_IOERR, sqlite3.SQLITE_FULL}
)


def gave_up_on_a_lock(error: OperationalError) -> bool:
    """Whether ``error`` is the database giving up on a lock that another transaction
    holds, so that the transaction changed nothing and may be run again: SQLite's busy
    result (its busy timeout ran out, or a write found its read snapshot stale),
    PostgreSQL's ``lock_timeout``, a deadlock or a serialization failure; not a lost
    connection, a broken database or a table locked by the same connection (SQLITE_LOCKED)."""
    original = error.orig
    if isinstance(original, sqlite3.Error):
        return _sqlite_code(original) == sqlite3.SQLITE_BUSY
    return getattr(original, "sqlstate", None) in _LOCK_GIVE_UPS


def is_deadlock(error: OperationalError) -> bool:
    """Whether ``error`` is PostgreSQL's deadlock (one of :func:`gave_up_on_a_lock`'s): a
    lock-order bug to mend, not only a moment's contention, so it is logged as an error."""
    return getattr(error.orig, "sqlstate", None) == _DEADLOCK_DETECTED


def lost_the_database(error: OperationalError) -> bool:
    """Whether ``error`` is the database out of reach rather than a statement's fault: the
    connection lost or refused, the server shutting down or the database missing
    (PostgreSQL), the file unopenable, failing or full (SQLite). A write whose connection
    was lost during its commit may have been applied."""
    original = error.orig
    if isinstance(original, sqlite3.Error):
        return _sqlite_code(original) in _SQLITE_BROKEN_FILE
    if error.connection_invalidated:
        return True
    if not hasattr(original, "sqlstate"):  # not psycopg's
        return False
    sqlstate = original.sqlstate
    # psycopg gives no SQLSTATE to a connection it could not open (refused, timed out, or
    # its password refused: a configuration error, which the driver's message then says)
    return sqlstate is None or sqlstate.startswith("08") or sqlstate in _SERVER_GONE


def lost_at_commit(error: OperationalError) -> bool:
    """Whether ``error`` (one that :func:`lost_the_database`) may have taken a commit with
    it: PostgreSQL's connection lost outside any statement, which is where the COMMIT is
    sent. SQLite's commit is local: an error means it did not happen."""
    return (
        not isinstance(error.orig, sqlite3.Error)
        and error.connection_invalidated
        and error.statement is None
    )


def _sqlite_code(error: sqlite3.Error) -> int:
    return getattr(error, "sqlite_errorcode", 0) & 0xFF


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
