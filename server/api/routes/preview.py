"""The 3D preview behind the API: the viser page and its websocket, proxied.

The preview process (``console.preview``, started by ``exo up`` with the first preview)
listens on loopback only; the browser reaches it
through these two routes at ``/console/preview/{trajectory_id}``, each checking the cookie
login exactly as the API does (unknown, revoked, deactivated, expired after inactivity, or
still on its one-time password: refused), the role as ``GET /trajectories/{id}`` does (an
admin: 403) and the trajectory's patient as it does (another therapist's patient: refused
like an unknown id, 404). The
websocket also requires a same-origin ``Origin``. For each websocket the trajectory is
handed to the preview process under a fresh random token (``console.preview.spool``) and
the connection is opened at ``/scene/<token>``, so every browser gets its own scene. The
login is re-checked every ``LOGIN_RECHECK_S`` and the preview closes when it ends.

Errors are HTML sentences (the page sits in an iframe); none of this is in OpenAPI.
"""

from __future__ import annotations

import asyncio
import contextlib
import html
from dataclasses import dataclass

import anyio
import httpx
import websockets
from fastapi import APIRouter, Request, WebSocket, WebSocketDisconnect
from fastapi.responses import HTMLResponse
from sqlalchemy import select
from starlette.applications import Starlette
from websockets.asyncio.client import ClientConnection

from console.preview import spool
from console.preview.errors import PreviewUnavailable
from server.api import access
from server.api.cookies import SESSION_COOKIE
from server.api.login import EXPIRED, Login, find_login, login_refusal
from server.db.sessions import Database
from server.db.types import utc_now
from server.errors import NotFound
from server.models import Job, MotionRequest, Patient, Role
from server.security.tokens import token_digest
from server.settings import Settings

router = APIRouter(prefix="/console/preview", include_in_schema=False)
LOGIN_RECHECK_S = 5.0
PREVIEW_ROLES = (Role.THERAPIST, Role.ENGINEER)  # as GET /trajectories/{id}
PREVIEW_START_TIMEOUT_S = 60.0
UPSTREAM_OPEN_TIMEOUT_S = 10.0
# Application close codes of the websocket (4000-4999), mirroring the HTTP refusals.
CLOSE_NOT_AUTHENTICATED, CLOSE_NOT_FOUND, CLOSE_UNAVAILABLE = 4401, 4404, 4503


class PreviewRefused(Exception):
    """Why a preview is not shown: a sentence for people and the matching HTTP status."""

    def __init__(self, status: int, sentence: str) -> None:
        super().__init__(sentence)
        self.status = status
        self.sentence = sentence


@dataclass(frozen=True)
class PreviewSubject:
    """What a permitted preview shows."""

    auth_id: int
    trajectory_file: bytes
    wearer: dict[str, float]
    title: str


def live_auth(db: Database, settings: Settings, token: str | None) -> Login:
    """The live login of a session cookie, by the rules of ``deps.get_auth_session``."""
    if not token:
        raise PreviewRefused(401, "You are not logged in. Log in to the console again.")
    with db.session("read") as session:
        auth = find_login(session.connection(), token_digest(token))
    refusal = login_refusal(auth, utc_now(), settings.session_inactivity_timeout_s)
    if refusal == EXPIRED:
        raise PreviewRefused(401, "Your login expired after inactivity. Log in again.")
    if refusal is not None or auth is None:  # ENDED, or any reason added later
        raise PreviewRefused(401, "Your login has ended. Log in to the console again.")
    if auth.user.must_change_password:
        raise PreviewRefused(403, "Choose your own password first.")
    return auth


def _subject(
    db: Database, settings: Settings, token: str | None, trajectory_id: int
) -> PreviewSubject:
    auth = live_auth(db, settings, token)
    if auth.user.role not in PREVIEW_ROLES:
        # the API's rule: a role that may not use a route is refused as such (403), before
        # any object is looked up; another therapist's patient answers like an unknown id
        raise PreviewRefused(
            403, "Your role does not allow this: previews are for therapists and engineers."
        )
    with db.session("read") as session:
        try:
            trajectory = access.trajectory_for(session, auth.user, trajectory_id)
        except NotFound as error:
            raise PreviewRefused(404, "This trajectory does not exist or is not yours.") from error
        patient = session.get(Patient, trajectory.patient_id)
        kind = session.scalar(
            select(MotionRequest.type).join(Job).where(Job.id == trajectory.job_id)
        )
        return PreviewSubject(
            auth.id,
            trajectory.file,
            patient.wearer,
            f"{kind.value.capitalize()} for patient {patient.code} · trajectory {trajectory.id}",
        )


def _error_page(error: PreviewRefused) -> HTMLResponse:
    body = (
        "<!doctype html><html lang='en'><meta charset='utf-8'><title>3D preview</title>"
        "<body style='font:18px system-ui,sans-serif;color:#1d2733;margin:2rem'>"
        f"<p role='alert'>{html.escape(error.sentence)}</p></body></html>"
    )
    return HTMLResponse(body, status_code=error.status, headers={"Cache-Control": "no-store"})


async def _address(app: Starlette, settings: Settings) -> spool.Address:
    """The preview process's address; under ``exo up`` it is started on first use and
    waited for up to ``PREVIEW_START_TIMEOUT_S``."""
    start = getattr(app.state, "start_preview", None)
    if start is not None:
        await anyio.to_thread.run_sync(start)
    deadline = anyio.current_time() + (PREVIEW_START_TIMEOUT_S if start else 0.0)
    while True:
        try:
            return spool.read_address(settings.data_dir)
        except PreviewUnavailable as error:
            if anyio.current_time() >= deadline:
                raise PreviewRefused(
                    503, "The 3D preview is not running right now. Reload in a moment."
                ) from error
        await anyio.sleep(0.2)


@router.get("/{trajectory_id}", response_class=HTMLResponse)
async def preview_page(trajectory_id: int, request: Request) -> HTMLResponse:
    """The viser client page for one trajectory (it then opens the websocket below)."""
    db: Database = request.app.state.database
    settings: Settings = request.app.state.settings
    token = request.cookies.get(SESSION_COOKIE)
    try:
        await anyio.to_thread.run_sync(_subject, db, settings, token, trajectory_id)
        address = await _address(request.app, settings)
        async with httpx.AsyncClient(timeout=10) as client:
            page = await client.get(f"http://127.0.0.1:{address.port}/")
        page.raise_for_status()
    except PreviewRefused as error:
        return _error_page(error)
    except httpx.HTTPError:
        return _error_page(PreviewRefused(503, "The 3D preview did not answer. Reload soon."))
    return HTMLResponse(page.text, headers={"Cache-Control": "no-store"})


def _same_origin(websocket: WebSocket) -> bool:
    origin = websocket.headers.get("origin", "")
    host = websocket.headers.get("host", "")
    return bool(host) and origin.split("://", 1)[-1] == host


async def _pump_to_upstream(websocket: WebSocket, upstream: ClientConnection) -> None:
    while True:
        message = await websocket.receive()
        if message["type"] == "websocket.disconnect":
            return
        data = message.get("bytes")
        await upstream.send(data if data is not None else message.get("text", ""))


async def _pump_to_browser(websocket: WebSocket, upstream: ClientConnection) -> None:
    async for data in upstream:
        if isinstance(data, bytes):
            await websocket.send_bytes(data)
        else:
            await websocket.send_text(data)


async def _watch_login(db: Database, settings: Settings, token: str | None) -> None:
    """Return once the login is no longer live (logout, revocation, expiry)."""
    while True:
        await asyncio.sleep(LOGIN_RECHECK_S)
        try:
            await anyio.to_thread.run_sync(live_auth, db, settings, token)
        except PreviewRefused:
            return


@router.websocket("/{trajectory_id}")
async def preview_socket(websocket: WebSocket, trajectory_id: int) -> None:
    """Proxy one browser's viser websocket to its own scene in the preview process."""
    db: Database = websocket.app.state.database
    settings: Settings = websocket.app.state.settings
    token = websocket.cookies.get(SESSION_COOKIE)
    if not _same_origin(websocket):
        await websocket.close(CLOSE_NOT_AUTHENTICATED, "cross-origin preview refused")
        return
    try:
        subject = await anyio.to_thread.run_sync(_subject, db, settings, token, trajectory_id)
        address = await _address(websocket.app, settings)
    except PreviewRefused as error:
        code = {401: CLOSE_NOT_AUTHENTICATED, 403: CLOSE_NOT_AUTHENTICATED, 404: CLOSE_NOT_FOUND}
        await websocket.close(code.get(error.status, CLOSE_UNAVAILABLE), error.sentence)
        return
    offered = websocket.scope.get("subprotocols", [])
    subprotocol = next((p for p in offered if p.startswith("viser-v")), None)
    scene = spool.hand_over(
        settings.data_dir, subject.trajectory_file, subject.wearer, subject.title
    )
    try:
        async with websockets.connect(
            f"ws://127.0.0.1:{address.port}/scene/{scene}",
            subprotocols=[subprotocol] if subprotocol else None,
            open_timeout=UPSTREAM_OPEN_TIMEOUT_S,
            max_size=None,
            compression=None,
        ) as upstream:
            await websocket.accept(subprotocol=upstream.subprotocol)
            tasks = [
                asyncio.create_task(_pump_to_upstream(websocket, upstream)),
                asyncio.create_task(_pump_to_browser(websocket, upstream)),
                asyncio.create_task(_watch_login(db, settings, token)),
            ]
            try:
                await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
            finally:
                for task in tasks:
                    task.cancel()
                await asyncio.gather(*tasks, return_exceptions=True)
    except (OSError, websockets.InvalidHandshake, TimeoutError):
        await websocket.close(CLOSE_UNAVAILABLE, "the 3D preview did not answer")
    finally:
        spool.discard(settings.data_dir, scene)
    with contextlib.suppress(RuntimeError, WebSocketDisconnect):
        await websocket.close()
