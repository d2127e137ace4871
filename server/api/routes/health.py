"""Liveness of the API and its database (no login needed)."""

from __future__ import annotations

from importlib.metadata import version

from fastapi import APIRouter, Request
from sqlalchemy import text

from server.api.deps import ReadSession
from server.api.schemas.health import HealthPublic, WorkerLivenessPublic

router = APIRouter(tags=["health"])
# The installed distribution's version, read once: importlib.metadata scans sys.path per call.
VERSION = version("recupera-exo")


@router.get("/health")
async def health(request: Request, session: ReadSession) -> HealthPublic:
    """``ok`` when the database answers a query and the supervised processes (the worker,
    the hardware supervisor and, once the first preview started it, the 3D preview) run, if
    ``exo up`` supervises them; ``degraded`` otherwise."""
    session.execute(text("SELECT 1"))
    worker = _liveness(request, "worker_liveness")
    supervisor = _liveness(request, "supervisor_liveness")
    preview = _liveness(request, "preview_liveness")
    down = any(p is not None and not p.alive for p in (worker, supervisor, preview))
    return HealthPublic(
        status="degraded" if down else "ok",
        database=session.get_bind().dialect.name,
        version=VERSION,
        worker=worker,
        supervisor=supervisor,
        preview=preview,
    )


def _liveness(request: Request, name: str) -> WorkerLivenessPublic | None:
    liveness = getattr(request.app.state, name, None)
    if liveness is None:
        return None
    current = liveness()
    if current is None:  # supervised, not started yet (the preview starts on first use)
        return None
    return WorkerLivenessPublic(
        alive=current.alive, restarts=current.restarts, last_exit_code=current.last_exit_code
    )
