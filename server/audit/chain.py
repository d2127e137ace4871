"""Appending to and verifying the hash-chained audit log.

``entry_hash[i] = SHA-256(prev_hash[i] || canonical_json(body[i]))`` with
``prev_hash[i] = entry_hash[i-1]`` and ``prev_hash[0] = GENESIS``. Changing, inserting or
deleting any row breaks the equation at that row or the next; removing the newest rows is
caught by the head anchored outside the database (:mod:`server.audit.anchor`).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from sqlalchemy import select, text
from sqlalchemy.orm import Session

from server.audit.anchor import ChainHead, advance_head
from server.db.sessions import Database
from server.db.types import utc_now
from server.models import AuditEntry

GENESIS = "0" * 64
# Any constant works: it names the lock that serialises appends on PostgreSQL.
_PG_AUDIT_LOCK_KEY = 0x45584F41
# session.info key: the heads appended in the open transaction, anchored after its commit.
PENDING_HEADS = "exo_audit_pending_heads"


def anchored(db: Database, audit_head: Path) -> Database:
    """``db``, with the newest audit entry of every committed transaction anchored in the
    ``audit_head`` file (:mod:`server.audit.anchor`); a rolled-back one anchors nothing."""

    def anchor_appended(session: Session) -> None:
        heads: list[ChainHead] = session.info.pop(PENDING_HEADS, [])
        if heads:
            advance_head(audit_head, max(heads, key=lambda head: head.id))

    def forget_appended(session: Session) -> None:
        session.info.pop(PENDING_HEADS, None)

    db.listen("after_commit", anchor_appended)
    db.listen("after_rollback", forget_appended)
    return db


def _entry_body(entry: AuditEntry) -> bytes:
    body = {
        "id": entry.id,
        "at": entry.at.isoformat(),
        "actor_id": entry.actor_id,
        "actor": entry.actor,
        "action": entry.action,
        "target": entry.target,
        "details": entry.details,
    }
    return json.dumps(body, sort_keys=True, separators=(",", ":")).encode()


def entry_hash(prev_hash: str, entry: AuditEntry) -> str:
    """The chain hash of ``entry`` following ``prev_hash`` (both hex SHA-256)."""
    return hashlib.sha256(prev_hash.encode() + _entry_body(entry)).hexdigest()


class Actor(Protocol):
    """Who an entry names: an account (``User``) or a request's caller
    (``server.api.login.Caller``)."""

    @property
    def id(self) -> int: ...

    @property
    def username(self) -> str: ...


def append(
    session: Session,
    action: str,
    *,
    actor: Actor | None,
    target: str = "",
    details: dict[str, Any] | None = None,
) -> AuditEntry:
    """Append one entry in the caller's (durable) transaction; never log secrets in ``details``."""
    if session.bind is not None and session.get_bind().dialect.name == "postgresql":
        session.execute(text("SELECT pg_advisory_xact_lock(:key)"), {"key": _PG_AUDIT_LOCK_KEY})
    last = session.execute(
        select(AuditEntry.id, AuditEntry.entry_hash).order_by(AuditEntry.id.desc()).limit(1)
    ).first()
    prev_hash = last.entry_hash if last else GENESIS
    entry = AuditEntry(
        id=(last.id + 1) if last else 1,
        at=utc_now().replace(microsecond=0),
        actor_id=actor.id if actor else None,
        actor=actor.username if actor else "",
        action=action,
        target=target,
        details=details or {},
        prev_hash=prev_hash,
    )
    entry.entry_hash = entry_hash(prev_hash, entry)
    session.add(entry)
    session.flush()
    session.info.setdefault(PENDING_HEADS, []).append(ChainHead(entry.id, entry.entry_hash))
    return entry


@dataclass(frozen=True)
class ChainReport:
    """Result of :func:`verify`: ``first_bad_id`` is None when the chain is intact."""

    entries: int
    first_bad_id: int | None
    reason: str | None

    @property
    def ok(self) -> bool:
        """Whether every entry matched its hash and its predecessor."""
        return self.first_bad_id is None


def verify(session: Session, head: ChainHead | None = None) -> ChainReport:
    """Recompute the chain in id order and report the first entry that does not match.

    With ``head`` (the anchored newest entry), that entry must be present and unchanged,
    so removing entries from the end is reported too.
    """
    report = _verify_links(session)
    if not report.ok or head is None:
        return report
    anchored = session.get(AuditEntry, head.id)
    if anchored is None:
        return ChainReport(
            report.entries, head.id, f"entry {head.id}, the anchored chain head, is missing"
        )
    if anchored.entry_hash != head.entry_hash:
        return ChainReport(
            report.entries, head.id, f"entry {head.id} differs from the anchored chain head"
        )
    return report


def _verify_links(session: Session) -> ChainReport:
    prev_hash = GENESIS
    expected_id = 1
    count = 0
    for entry in session.scalars(select(AuditEntry).order_by(AuditEntry.id)):
        count += 1
        if entry.id != expected_id:
            return ChainReport(count, entry.id, f"entry {expected_id} is missing")
        if entry.prev_hash != prev_hash:
            return ChainReport(count, entry.id, "prev_hash does not match the previous entry")
        if entry.entry_hash != entry_hash(prev_hash, entry):
            return ChainReport(count, entry.id, "entry_hash does not match the entry's content")
        prev_hash = entry.entry_hash
        expected_id += 1
    return ChainReport(count, None, None)
