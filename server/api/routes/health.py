"""Liveness of the API and its database (no login needed)."""

from __future__ import annotations

from importlib.metadata import version

from fastapi import APIRouter, Request
from sqlalchemy import text

from server.api.deps import ReadSession
from server.api.schemas.health import HealthPublic, WorkerLivenessPublic

router = APIRouter(tags=["health"])


@router.get("/health")
def health(request: Request, session: ReadSession) -> HealthPublic:
    """``ok`` when the database answers a query (and the supervised worker runs, if any)."""
    session.execute(text("SELECT 1"))
    liveness = getattr(request.app.state, "worker_liveness", None)
    worker = None
    if liveness is not None:
        current = liveness()
        worker = WorkerLivenessPublic(
            alive=current.alive, restarts=current.restarts, last_exit_code=current.last_exit_code
        )
    return HealthPublic(
        status="degraded" if worker is not None and not worker.alive else "ok",
        database=session.get_bind().dialect.name,
        version=version("recupera-exo"),
        worker=worker,
    )
