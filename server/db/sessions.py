"""ORM sessions bound to one transaction kind (read, write or durable)."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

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
        """A session in one transaction: committed on success, rolled back on any error."""
        with self.session(kind) as session, session.begin():
            yield session

    def dispose(self) -> None:
        """Close every pooled connection."""
        self.engine.dispose()
