"""The FastAPI application factory."""

from __future__ import annotations

import logging
import os
import threading
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from fastapi import FastAPI
from fastapi.responses import RedirectResponse
from fastapi.staticfiles import StaticFiles

from hardware.pacing import request_cpu_latency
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
from server.api.stop_logins import RecentLogins
from server.audit.anchor import head_path
from server.audit.chain import anchored
from server.db.engine import make_engine
from server.db.sessions import Database
from server.motion_params import resolve_params_checker
from server.queue.runner import resolve_hook, run_warm_up
from server.security.login_guard import LoginGuard
from server.settings import Settings
from server.supervisor.channel import ChannelClient, socket_path

logger = logging.getLogger(__name__)


def console_static_dir(settings: Settings) -> Path:
    """Folder served at ``/console``: the setting, or ``static/`` of the console package."""
    if settings.console_dir is not None:
        return settings.console_dir
    return Path(__file__).resolve().parents[2] / "console" / "static"


def hold_cpu_latency(settings: Settings) -> int | None:
    """A 0 us CPU wake-up latency request on ``settings.cpu_latency_device``, held while the
    returned file descriptor stays open; None when the setting is empty or the device may
    not be written (not root), which is logged: the API then runs without it.

    Why: on a host whose idle cores halt (this project's KVM guest: cpuidle ``haltpoll``) a
    request that arrives at an idle core finds it cold, and the same work costs about 1.5 x
    the CPU (docs/service.md, "The cold-core cost"). With the request the kernel keeps idle
    cores polling, for every process on the machine: idle power as if busy, the trade a
    latency-critical appliance makes (tuned's latency-performance profile does the same).
    """
    if settings.cpu_latency_device is None:
        return None
    fd = request_cpu_latency(settings.cpu_latency_device)
    if fd is None:
        logger.warning(
            "the API runs without a CPU latency request: %s cannot be written "
            "(root only; EXO_CPU_LATENCY_DEVICE= turns the request off)",
            settings.cpu_latency_device,
        )
    else:
        logger.info("holding a 0 us CPU latency request on %s", settings.cpu_latency_device)
    return fd


def start_warm_up(settings: Settings) -> threading.Thread | None:
    """The params checker module's ``warm_up()`` in a background thread, as a worker warms
    its runner up before it polls, or None (``api_warm_up`` off, or no such hook).

    The solver's builds the default model's hybrid model, whose kinematic part every
    wearer's feasibility analysis uses: without it the first ``POST /motions`` of a walk
    with a patient took 1.6-1.8 s instead of 0.2 s (docs/service.md, "Job queue"). It holds
    the GIL for much of its ~3.6 s, so requests of the API's first seconds wait longer; no
    motion runs then (the therapist has still to log in, plan and approve one).
    """
    warm_up = resolve_hook(settings.params_checker, "warm_up") if settings.api_warm_up else None
    if warm_up is None:
        return None
    thread = threading.Thread(
        target=run_warm_up,
        args=(warm_up, settings.params_checker, logger),
        name="api-warm-up",
        daemon=True,  # a shutdown does not wait for it
    )
    thread.start()
    return thread


def create_app(settings: Settings, database: Database | None = None) -> FastAPI:
    """Build the API for ``settings``; the database must already be migrated."""
    db = database or anchored(Database(make_engine(settings)), head_path(settings.data_dir))

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        latency_fd = hold_cpu_latency(settings)
        app.state.cpu_latency_held = latency_fd is not None
        app.state.warm_up = start_warm_up(settings)
        try:
            yield
        finally:
            if latency_fd is not None:
                os.close(latency_fd)  # the kernel ends the request with the file
            app.state.cpu_latency_held = False
            db.dispose()

    app = FastAPI(
        title="Recupera-Reha service",
        version="1",
        description="Patients, motion requests, OCP jobs, trajectories, approvals, sessions.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.cpu_latency_held = False  # True while the lifespan holds the request
    app.state.warm_up = None  # the lifespan's warm-up thread (start_warm_up)
    app.state.database = db
    app.state.params_checker = resolve_params_checker(settings.params_checker)
    app.state.login_guard = LoginGuard(settings)
    app.state.recent_logins = RecentLogins()  # the stop path's (server.api.stop_logins)
    app.state.supervisor = ChannelClient(socket_path(settings.data_dir))
    install_error_handlers(app)
    app.add_middleware(PayloadLimitMiddleware, limit_bytes=settings.payload_limit_bytes)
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
        app.include_router(module.router, prefix=API_PREFIX)
    for module in (motion_types, actuator_series):  # the console's; not in OpenAPI yet
        app.include_router(module.router, prefix=API_PREFIX)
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
