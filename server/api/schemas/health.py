"""Health and audit verification bodies."""

from __future__ import annotations

from datetime import datetime
from typing import Any, Literal

from pydantic import BaseModel


class WorkerLivenessPublic(BaseModel):
    """A process ``exo up`` supervises (the worker, the hardware supervisor, the preview)."""

    alive: bool
    restarts: int
    last_exit_code: int | None


class HealthPublic(BaseModel):
    """Liveness of the API, its database and (under ``exo up``) its worker.

    ``status`` is ``degraded`` while a supervised process is down (it is being restarted);
    ``worker`` / ``supervisor`` are null when the API runs without them supervised (``exo
    worker`` / ``exo supervisor`` processes started elsewhere); ``preview`` is null until the
    first preview starts the 3D preview process, and without ``exo up``.
    """

    status: Literal["ok", "degraded"]
    database: str
    version: str
    worker: WorkerLivenessPublic | None = None
    supervisor: WorkerLivenessPublic | None = None
    preview: WorkerLivenessPublic | None = None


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
