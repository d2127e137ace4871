"""The FastAPI application factory."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import APIRouter, FastAPI
from fastapi.responses import RedirectResponse
from fastapi.staticfiles import StaticFiles

from server.api.deps import API_PREFIX
from server.api.errors import install_error_handlers
from server.api.payload_limit import PayloadLimitMiddleware
from server.api.routes import (
    actuator_series,
    audit,
    auth,
    health,
    jobs,
    motion_types,
    motions,
    patients,
    preview,
    reports,
    sessions,
    supervisor,
    trajectories,
    users,
)
from server.audit.anchor import head_path
from server.audit.chain import anchored
from server.db.engine import make_engine
from server.db.sessions import Database
from server.motion_params import resolve_params_checker
from server.security.login_guard import LoginGuard
from server.settings import Settings
from server.supervisor.channel import ChannelClient, socket_path


def console_static_dir(settings: Settings) -> Path:
    """Folder served at ``/console``: the setting, or ``static/`` of the console package."""
    if settings.console_dir is not None:
        return settings.console_dir
    return Path(__file__).resolve().parents[2] / "console" / "static"


def create_app(settings: Settings, database: Database | None = None) -> FastAPI:
    """Build the API for ``settings``; the database must already be migrated."""
    db = database or anchored(Database(make_engine(settings)), head_path(settings.data_dir))

    @asynccontextmanager
    async def lifespan(_app: FastAPI) -> AsyncIterator[None]:
        yield
        db.dispose()

    app = FastAPI(
        title="Recupera-Reha service",
        version="1",
        description="Patients, motion requests, OCP jobs, trajectories, approvals, sessions.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.database = db
    app.state.params_checker = resolve_params_checker(settings.params_checker)
    app.state.login_guard = LoginGuard(settings)
    app.state.supervisor = ChannelClient(socket_path(settings.data_dir))
    install_error_handlers(app)
    app.add_middleware(PayloadLimitMiddleware, limit_bytes=settings.payload_limit_bytes)
    api = APIRouter(prefix=API_PREFIX)
    routers = (
        health,
        auth,
        users,
        patients,
        motions,
        jobs,
        trajectories,
        sessions,
        reports,
        supervisor,
    )
    for module in (*routers, audit):
        api.include_router(module.router)
    for module in (motion_types, actuator_series):  # the console's; not in OpenAPI yet
        api.include_router(module.router)
    app.include_router(api)
    app.include_router(preview.router)  # before the /console mount, which would shadow it

    @app.get("/", include_in_schema=False)
    async def root() -> RedirectResponse:
        """The printed address leads to the console."""
        return RedirectResponse("/console/")

    app.mount(
        "/console",
        StaticFiles(directory=console_static_dir(settings), html=True, check_dir=False),
        name="console",
    )
    return app


def app_from_environment() -> FastAPI:
    """Factory for ``uvicorn --factory``: settings from ``EXO_*`` variables."""
    return create_app(Settings())
