"""Jobs: status, the live progress stream and cancellation."""

from __future__ import annotations

import logging
import time
from collections.abc import AsyncIterator
from typing import Annotated

import anyio
from fastapi import APIRouter, Depends, Query
from fastapi.sse import EventSourceResponse, ServerSentEvent
from sqlalchemy import select
from sqlalchemy.exc import OperationalError

from server.api import access
from server.api.deps import (
    DatabaseDep,
    LoginDep,
    ReadSession,
    SettingsDep,
    TherapistOrEngineer,
)
from server.api.login import live_caller
from server.api.one_hop import in_one_hop
from server.api.schemas.common import ERROR_RESPONSES, PathId
from server.api.schemas.jobs import JobPublic
from server.db.engine import gave_up_on_a_lock, lost_the_database
from server.db.sessions import Database
from server.errors import NotFound
from server.models import Job, JobState, MotionRequest, Role
from server.queue import claims

router = APIRouter(prefix="/jobs", tags=["jobs"], responses=ERROR_RESPONSES)
logger = logging.getLogger(__name__)


def job_public(job: Job) -> JobPublic:
    """The public view of ``job``."""
    return JobPublic.model_validate(job)


@router.get("")
def list_jobs(
    user: TherapistOrEngineer,
    session: ReadSession,
    state: JobState | None = None,
    limit: int = Query(100, ge=1, le=500),
) -> list[JobPublic]:
    """Jobs the caller reaches, newest first."""
    query = select(Job)
    if user.role == Role.THERAPIST:
        query = query.join(MotionRequest).where(
            MotionRequest.patient_id.in_(access.assigned_patient_ids(user.id))
        )
    if state is not None:
        query = query.where(Job.state == state)
    return [job_public(j) for j in session.scalars(query.order_by(Job.id.desc()).limit(limit))]


@router.get("/{job_id}")
async def get_job(job_id: PathId, user: TherapistOrEngineer, session: ReadSession) -> JobPublic:
    """A job's state, progress, error and trajectory id."""
    return JobPublic.model_validate(access.job_row_for(session.connection(), user, job_id))


async def _visible_job_id(job_id: PathId, user: TherapistOrEngineer, db: DatabaseDep) -> int:
    """Authorise the stream before it starts (404/403 cannot be sent mid-stream).

    Its own short session: a request-scoped one would hold a pooled connection and, on
    SQLite, a read snapshot (which stops WAL checkpoints) for the stream's whole life.
    """
    with db.session("read") as session:
        return access.job_row_for(session.connection(), user, job_id).id


VisibleJobId = Annotated[int, Depends(_visible_job_id)]


def _read_job(db: Database, job_id: int, login_id: int) -> tuple[JobPublic, int] | None:
    """The job and its progress sequence number, or None once the stream must end: the
    login ended (logout, revocation, the user deactivated) or the job is gone or out of
    reach (the user's role or assignments changed). Not its inactivity: the stream is the
    client's activity. Two indexed Core reads in a short session of their own."""
    with db.session("read") as session:
        connection = session.connection()
        caller = live_caller(connection, login_id)
        if caller is None:
            return None
        try:
            row = access.job_row_for(connection, caller, job_id)
        except NotFound:
            return None
        return JobPublic.model_validate(row), row.progress_seq


# Errors come as JSON before the stream starts; say so, or the route's
# text/event-stream media type would be documented for them too.
_JSON_ERRORS = {
    status: {
        "content": {"application/json": {"schema": {"$ref": "#/components/schemas/ErrorPublic"}}}
    }
    for status in ERROR_RESPONSES
}


@router.get("/{job_id}/events", response_class=EventSourceResponse, responses=_JSON_ERRORS)
async def job_events(
    visible_id: VisibleJobId, auth: LoginDep, db: DatabaseDep, settings: SettingsDep
) -> AsyncIterator[ServerSentEvent]:
    """Server-sent events: ``state`` on each state change, ``progress`` on each new
    iteration report; the stream ends after a terminal state, when the login ends
    (logout, revocation, deactivation), when the job is deleted or out of reach, or after
    ``sse_max_s`` [s], when the client reconnects.

    Each event's data is the job as ``GET /jobs/{id}`` returns it; its id is the job's
    progress sequence number.

    A poll that meets a lock held too long (a migration's, on PostgreSQL) is skipped and
    the next one tries again; a database out of reach ends the stream (the client's
    reconnection then gets the 503 as JSON).
    """
    deadline = time.monotonic() + settings.sse_max_s
    last_seq, last_state = -1, None
    while True:
        # in a thread: unlike a request's reads, every open stream polls, and on PostgreSQL a
        # read waits on the network and on any ACCESS EXCLUSIVE lock (a migration)
        try:
            current = await anyio.to_thread.run_sync(_read_job, db, visible_id, auth.id)
        except OperationalError as error:
            # the response has started: no status can be sent, and an exception would only
            # tear the connection down with a traceback in the log
            if lost_the_database(error):
                logger.warning("job %d's event stream ends: %s", visible_id, error.orig)
                return
            if not gave_up_on_a_lock(error):
                logger.exception("job %d's event stream fails", visible_id)
                return
            logger.warning("job %d's event stream skips a poll: %s", visible_id, error.orig)
        else:
            if current is None:
                return
            job, seq = current
            if job.state != last_state or seq != last_seq:
                event = "state" if job.state != last_state else "progress"
                yield ServerSentEvent(event=event, data=job.model_dump(mode="json"), id=str(seq))
                last_seq, last_state = seq, job.state
            if job.state.terminal:
                return
        if time.monotonic() > deadline:
            return
        await anyio.sleep(settings.sse_poll_s)


@router.post("/{job_id}/cancel")
@in_one_hop
def cancel_job(job_id: PathId, user: TherapistOrEngineer, db: DatabaseDep) -> JobPublic:
    """Cancel a queued job at once, or ask a running job's worker to stop (409 if finished)."""
    with db.transaction("write") as session:
        job = access.job_for(session, user, job_id)
        claims.request_cancel(session, job)
        session.flush()
        return job_public(job)
