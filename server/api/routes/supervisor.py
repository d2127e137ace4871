"""The hardware supervisor: its state, a session's pre-flight, arm, start, stop, telemetry.

The API talks to the supervisor process over its channel (:mod:`server.supervisor.channel`);
the supervisor records every transition in the audit log. A therapist of the session's
patient pre-flights, arms, starts and sends the console heartbeat; **stop and emergency
stop are never refused to a logged-in user of any role** (no object check, no CSRF token or
password change needed: see ``deps._STOP_PATH``).
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import AsyncIterator
from typing import Annotated, Any

import anyio
from fastapi import APIRouter, Depends, Request
from fastapi.sse import EventSourceResponse, ServerSentEvent
from sqlalchemy.exc import SQLAlchemyError

from server.api import access
from server.api.deps import (
    CurrentUser,
    DatabaseDep,
    LoginDep,
    ReadSession,
    Therapist,
    TherapistOrEngineer,
)
from server.api.login import Caller, live_caller
from server.api.one_hop import in_one_hop
from server.api.schemas.common import ERROR_RESPONSES, PathId
from server.api.schemas.supervisor import (
    ArmPublic,
    HeartbeatPublic,
    PosePublic,
    PreflightPublic,
    StopPublic,
    SupervisorPublic,
)
from server.db.sessions import Database
from server.errors import NotFound, SupervisorRefused, SupervisorUnavailable
from server.models import Role
from server.supervisor import channel

router = APIRouter(tags=["supervisor"], responses=ERROR_RESPONSES)
logger = logging.getLogger(__name__)
ARM_TIMEOUT_S = 120.0  # arming builds the set-point table: seconds for a long walk
STOP_TIMEOUT_S = 2.0
TELEMETRY_PERIOD_S = 0.05  # 20 Hz
# How often an open telemetry stream reads its login and its session's reach again [s]
TELEMETRY_RECHECK_S = 1.0


async def get_channel(request: Request) -> channel.ChannelClient:
    """The channel to the supervisor process of this service's data folder."""
    return request.app.state.supervisor


Channel = Annotated[channel.ChannelClient, Depends(get_channel)]


def _call(client: channel.ChannelClient, command: str, user: Caller, **args: Any) -> Any:
    try:
        return client.call(command, actor=user.username, actor_id=user.id, **args)
    except channel.CommandRefused as refused:
        raise SupervisorRefused(refused.code, refused.message) from refused
    except channel.SupervisorUnavailable as error:
        raise SupervisorUnavailable(str(error)) from error


async def _stop(client: channel.ChannelClient, command: str, user: Caller) -> StopPublic:
    """The stop's path: on the event loop, no thread hop after the login check."""
    try:
        result = await client.call_async(
            command, actor=user.username, actor_id=user.id, timeout_s=STOP_TIMEOUT_S
        )
    except channel.CommandRefused as refused:
        raise SupervisorRefused(refused.code, refused.message) from refused
    except channel.SupervisorUnavailable as error:
        raise SupervisorUnavailable(str(error)) from error
    return StopPublic.model_validate(result)


@router.get("/supervisor")
def get_supervisor(user: CurrentUser, client: Channel) -> SupervisorPublic:
    """State, loaded session, loop rate [Hz] and the faults not yet acknowledged."""
    return SupervisorPublic.model_validate(_call(client, "status", user))


@router.post("/supervisor/acknowledge")
@in_one_hop
def acknowledge(user: TherapistOrEngineer, client: Channel) -> SupervisorPublic:
    """A person acknowledges the faults (from ``fault``: the drives are reset, inactive)."""
    _call(client, "acknowledge", user)
    return SupervisorPublic.model_validate(_call(client, "status", user))


@router.post("/supervisor/release")
@in_one_hop
def release(user: Therapist, client: Channel) -> SupervisorPublic:
    """Holding -> inactive: the drives are switched off (secure the wearer first)."""
    return SupervisorPublic.model_validate(_call(client, "release", user))


@router.get("/supervisor/pose")
def measured_pose(user: TherapistOrEngineer, client: Channel) -> PosePublic:
    """The robot's measured pose, actuators and independent joints [m, rad]."""
    return PosePublic.model_validate(_call(client, "pose", user))


async def _own_session(session: ReadSession, user: Therapist, session_id: PathId) -> int:
    """The session's id if its patient is the caller's (two indexed reads, on the loop)."""
    return access.therapy_session_for(session, user, session_id).id


OwnSession = Annotated[int, Depends(_own_session)]


@router.post("/sessions/{session_id}/preflight")
@in_one_hop
def preflight(session_id: OwnSession, user: Therapist, client: Channel) -> PreflightPublic:
    """Every pre-flight check of the session against the limits and the measured robot."""
    result = _call(client, "preflight", user, session_id=session_id, timeout_s=ARM_TIMEOUT_S)
    return PreflightPublic.model_validate(result)


@router.post("/sessions/{session_id}/arm")
@in_one_hop
def arm(session_id: OwnSession, user: Therapist, client: Channel) -> ArmPublic:
    """Pre-flight again and, if it passes, enable the drives holding the start pose."""
    result = _call(client, "arm", user, session_id=session_id, timeout_s=ARM_TIMEOUT_S)
    return ArmPublic.model_validate(result)


@router.post("/sessions/{session_id}/start")
@in_one_hop
def start(session_id: OwnSession, user: Therapist, client: Channel) -> SupervisorPublic:
    """Start the armed session (send a heartbeat first: it must be fresh)."""
    return SupervisorPublic.model_validate(_call(client, "start", user, session_id=session_id))


@router.post("/sessions/{session_id}/heartbeat")
@in_one_hop
def heartbeat(session_id: OwnSession, user: Therapist, client: Channel) -> HeartbeatPublic:
    """Renew the console's liveness token; without it a running motion stops by itself."""
    result = _call(client, "heartbeat", user, session_id=session_id)
    return HeartbeatPublic.model_validate(result)


@router.post("/sessions/{session_id}/stop")
async def stop(session_id: PathId, user: CurrentUser, client: Channel) -> StopPublic:
    """A controlled stop into a held posture (category 2); never refused to a logged-in user."""
    del session_id  # the robot runs one session: any stop stops it
    return await _stop(client, "stop", user)


@router.post("/sessions/{session_id}/estop")
async def estop(session_id: PathId, user: CurrentUser, client: Channel) -> StopPublic:
    """The emergency stop: the fastest controlled stop into a held posture; never refused."""
    del session_id
    return await _stop(client, "estop", user)


# Errors come as JSON before the stream starts.
_JSON_ERRORS = {
    status: {
        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorPublic"}}}
    }
    for status in ERROR_RESPONSES
}


async def _watchable_session(session_id: PathId, user: Therapist, db: DatabaseDep) -> int:
    """The session's id if its patient is the caller's, read in a short session of its own
    (on the loop): the request's ``ReadSession`` would stay open, a pooled connection and on
    SQLite a read snapshot that stops WAL checkpoints, for the stream's whole life."""
    with db.session("read") as session:
        return access.therapy_session_for(session, user, session_id).id


@router.get(
    "/sessions/{session_id}/telemetry",
    response_class=EventSourceResponse,
    responses=_JSON_ERRORS,
)
async def telemetry(
    session_id: Annotated[int, Depends(_watchable_session)],
    auth: LoginDep,
    client: Channel,
    db: DatabaseDep,
    request: Request,
) -> AsyncIterator[ServerSentEvent]:
    """Server-sent ``telemetry`` events at 20 Hz: state, reference and measured actuator
    positions [m, rad]; the stream ends when the supervisor goes away, when the login ends
    (logout, revocation, deactivation) or the session's patient leaves the caller's reach
    (read again every ``TELEMETRY_RECHECK_S`` in a pool thread beside the stream, which goes
    on while a read waits), or after ``sse_max_s`` [s], when the client reconnects."""
    settings = request.app.state.settings
    deadline = time.monotonic() + settings.sse_max_s
    recheck_at = time.monotonic() + TELEMETRY_RECHECK_S
    check: asyncio.Future[bool] | None = None
    stream = client.subscribe(TELEMETRY_PERIOD_S)
    try:
        while time.monotonic() < deadline:
            sample = await anyio.to_thread.run_sync(next, stream, None)
            if sample is None:
                return
            if check is not None and check.done():
                if not check.result():
                    return
                check, recheck_at = None, time.monotonic() + TELEMETRY_RECHECK_S
            if check is None and time.monotonic() >= recheck_at:
                check = asyncio.ensure_future(
                    anyio.to_thread.run_sync(_still_reached, db, session_id, auth.id)
                )
            yield ServerSentEvent(event="telemetry", data=sample)
    except channel.SupervisorUnavailable:
        return
    finally:
        stream.close()
        if check is not None:
            if check.done() and not check.cancelled():
                check.exception()  # read, so asyncio does not log it as never retrieved
            check.cancel()


def _still_reached(db: Database, session_id: int, login_id: int) -> bool:
    """Whether login ``login_id`` may still watch session ``session_id``: not ended, a
    therapist's, the session's patient assigned to them. A database that cannot answer
    keeps the stream (its samples come from the supervisor, and a therapist watching a
    motion must not lose sight of it over a database lock), the next check reads again."""
    try:
        with db.session("read") as session:
            caller = live_caller(session.connection(), login_id)
            if caller is None or caller.role != Role.THERAPIST:
                return False
            access.therapy_session_for(session, caller, session_id)
            return True
    except NotFound:
        return False
    except SQLAlchemyError as error:  # a refusal, a pool timeout: the next check reads again
        logger.warning("session %d's telemetry keeps its stream unchecked: %s", session_id, error)
        return True
