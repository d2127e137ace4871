"""Liveness of the API and its database (no login needed)."""

from __future__ import annotations

from importlib.metadata import version

from fastapi import APIRouter
from sqlalchemy import text

from server.api.deps import ReadSession
from server.api.schemas.health import HealthPublic

router = APIRouter(tags=["health"])


@router.get("/health")
def health(session: ReadSession) -> HealthPublic:
    """``ok`` when the database answers a query."""
    session.execute(text("SELECT 1"))
    return HealthPublic(
        status="ok", database=session.get_bind().dialect.name, version=version("recupera-exo")
    )
