"""Health and audit verification bodies."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel


class HealthPublic(BaseModel):
    """Liveness of the API and its database."""

    status: Literal["ok"]
    database: str
    version: str


class AuditEntryPublic(BaseModel):
    """One audit entry."""

    id: int
    at: datetime
    actor: str
    action: str
    target: str
    details: dict[str, Any]
    entry_hash: str


class AuditVerifyPublic(BaseModel):
    """Result of recomputing the audit chain."""

    ok: bool
    entries: int
    first_bad_id: int | None
    reason: str | None
