"""The audit trail, for admins: entries and chain verification."""

from __future__ import annotations

from fastapi import APIRouter, Query
from sqlalchemy import select

from server.api.deps import Admin, ReadSession, SettingsDep
from server.api.schemas.common import ERROR_RESPONSES, MAX_ID
from server.api.schemas.health import AuditEntryPublic, AuditVerifyPublic
from server.audit import anchor, chain
from server.models import AuditEntry

router = APIRouter(prefix="/audit", tags=["audit"], responses=ERROR_RESPONSES)


@router.get("")
def list_entries(
    _admin: Admin,
    session: ReadSession,
    after_id: int = Query(0, ge=0, le=MAX_ID),
    limit: int = Query(100, ge=1, le=1000),
) -> list[AuditEntryPublic]:
    """Entries after ``after_id``, oldest first."""
    rows = session.scalars(
        select(AuditEntry).where(AuditEntry.id > after_id).order_by(AuditEntry.id).limit(limit)
    )
    return [
        AuditEntryPublic(
            id=e.id,
            at=e.at,
            actor=e.actor,
            action=e.action,
            target=e.target,
            details=e.details,
            entry_hash=e.entry_hash,
        )
        for e in rows
    ]


@router.get("/verify")
def verify(_admin: Admin, session: ReadSession, settings: SettingsDep) -> AuditVerifyPublic:
    """Recompute the hash chain and check the head anchored outside the database;
    ``first_bad_id`` names the first altered (or missing anchored) entry."""
    try:
        head = anchor.read_head(anchor.head_path(settings.data_dir))
    except anchor.AnchorUnreadable as error:
        return AuditVerifyPublic(ok=False, entries=0, first_bad_id=None, reason=str(error))
    report = chain.verify(session, head)
    return AuditVerifyPublic(
        ok=report.ok,
        entries=report.entries,
        first_bad_id=report.first_bad_id,
        reason=report.reason,
    )
