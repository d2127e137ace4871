"""ORM sessions bound to one transaction kind (read, write or durable)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from sqlalchemy import Engine, event
from sqlalchemy.orm import Session, sessionmaker

from server.audit.anchor import ChainHead, advance_head
from server.audit.chain import PENDING_HEADS
from server.db.engine import TX_OPTION, TxKind


class Database:
    """One engine and a session factory per transaction kind.

    With ``audit_head``, the newest audit entry of every committed transaction is anchored
    in that file (:mod:`server.audit.anchor`); without it (tools, tests), nothing is.
    """

    def __init__(self, engine: Engine, *, audit_head: Path | None = None) -> None:
        self.engine = engine
        self.audit_head = audit_head
        self._factories = {
            kind: sessionmaker(
                bind=engine.execution_options(**{TX_OPTION: kind}), expire_on_commit=False
            )
            for kind in ("read", "write", "durable")
        }
        for factory in self._factories.values():
            event.listen(factory, "after_commit", self._anchor_appended)
            event.listen(factory, "after_rollback", _forget_appended)

    def _anchor_appended(self, session: Session) -> None:
        heads: list[ChainHead] = session.info.pop(PENDING_HEADS, [])
        if heads and self.audit_head is not None:
            advance_head(self.audit_head, max(heads, key=lambda head: head.id))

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


def _forget_appended(session: Session) -> None:
    """Entries of a rolled-back transaction were never committed: anchor none of them."""
    session.info.pop(PENDING_HEADS, None)
