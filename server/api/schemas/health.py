"""Health and audit verification bodies."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel


class WorkerLivenessPublic(BaseModel):
    """The worker process ``exo up`` supervises."""

    alive: bool
    restarts: int
    last_exit_code: int | None


class HealthPublic(BaseModel):
    """Liveness of the API, its database and (under ``exo up``) its worker.

    ``status`` is ``degraded`` while the supervised worker is down (it is being restarted);
    ``worker`` is null when the API runs without a supervised worker (``exo worker``
    processes elsewhere).
    """

    status: Literal["ok", "degraded"]
    database: str
    version: str
    worker: WorkerLivenessPublic | None = None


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
