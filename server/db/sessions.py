"""ORM sessions bound to one transaction kind (read, write or durable)."""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext

from sqlalchemy import Engine, event
from sqlalchemy.orm import Session, sessionmaker

from server.db.engine import TX_OPTION, TxKind


class Database:
    """One engine and a session factory per transaction kind.

    Layers above the database subscribe to its sessions' events with :meth:`listen` (the
    audit trail anchors its chain head after each commit, :func:`server.audit.chain.anchored`).
    """

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        # SQLite has one writer at a time. Writers of this process queue on this lock, handed
        # over at once, instead of in SQLite's busy handler, which sleeps 1, 2, 5, 10 ... ms
        # between tries; other processes (the worker) still meet busy_timeout. PostgreSQL
        # locks rows, so its writers run side by side.
        self._writer_lock = threading.RLock() if engine.dialect.name == "sqlite" else None
        self._factories = {
            kind: sessionmaker(
                bind=engine.execution_options(**{TX_OPTION: kind}), expire_on_commit=False
            )
            for kind in ("read", "write", "durable")
        }

    def listen(self, event_name: str, listener: Callable[[Session], None]) -> None:
        """Call ``listener(session)`` on ``event_name`` (e.g. "after_commit") of every session."""
        for factory in self._factories.values():
            event.listen(factory, event_name, listener)

    def session(self, kind: TxKind = "read") -> Session:
        """A new session whose transactions are of ``kind``; the caller commits and closes."""
        return self._factories[kind]()

    @contextmanager
    def transaction(self, kind: TxKind = "write") -> Iterator[Session]:
        """A session in one transaction: committed on success, rolled back on any error.

        On SQLite a write or durable transaction first takes the process's writer lock (so
        never open one on the event loop).
        """
        lock = self._writer_lock if kind != "read" and self._writer_lock else nullcontext()
        with lock, self.session(kind) as session, session.begin():
            yield session

    def dispose(self) -> None:
        """Close every pooled connection."""
        self.engine.dispose()
