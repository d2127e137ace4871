"""Motion requests: creating one queues its job."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Query, Request
from fastapi.exceptions import RequestValidationError
from sqlalchemy import bindparam, func, insert, select, text
from sqlalchemy.orm import Session, contains_eager

from server.api import access
from server.api.deps import DatabaseDep, ReadSession, SettingsDep, Therapist
from server.api.login import Caller
from server.api.one_hop import in_one_hop, reads_then_one_hop, route_hop
from server.api.routes.jobs import job_public
from server.api.schemas.common import ERROR_RESPONSES, MAX_ID, ErrorPublic, PathId
from server.api.schemas.jobs import JobPublic
from server.api.schemas.motions import MotionCreate, MotionPublic
from server.db.sessions import Database
from server.db.types import utc_now
from server.errors import NotFound, SupervisorUnavailable, TooManyJobs
from server.models import Job, JobState, MotionRequest
from server.models.patient import wearer_of
from server.motion_params import invalid_field
from server.motion_start import StartRefused, wants_measured_start, with_measured_start
from server.queue import claims
from server.settings import Settings
from server.supervisor import channel

# Namespace of the per-user advisory locks of the job quota (any constant).
_PG_QUOTA_LOCK_SPACE = 0x4A4F42

router = APIRouter(prefix="/motions", tags=["motions"], responses=ERROR_RESPONSES)


def _job_of(session: Session, motion_id: int) -> Job:
    return session.scalars(select(Job).where(Job.motion_request_id == motion_id)).one()


def _public(job: Job) -> MotionPublic:
    motion = job.motion_request
    return MotionPublic(
        id=motion.id,
        patient_id=motion.patient_id,
        type=motion.type,
        params=motion.params,
        requested_by=motion.requested_by_id,
        requested_at=motion.requested_at,
        job_id=job.id,
        job_state=job.state,
    )


def _invalid(field: str, reason: str) -> RequestValidationError:
    return RequestValidationError(
        [{"loc": ("body", "params", field), "msg": reason, "type": "invalid_parameter"}]
    )


def _start_params(request: Request, user: Caller, params: dict[str, Any]) -> dict[str, Any]:
    """``params``, with the robot's measured joints when the motion starts from them."""
    if not wants_measured_start(params):
        return params
    client = request.app.state.supervisor
    try:
        pose = client.call("pose", actor=user.username, actor_id=user.id)
    except channel.SupervisorUnavailable as error:
        raise SupervisorUnavailable(
            f"a motion from the measured pose needs the hardware supervisor: {error}"
        ) from error
    except channel.CommandRefused as refused:
        raise _invalid("start", f"the robot's pose cannot be read: {refused.message}") from refused
    try:
        return with_measured_start(params, pose)
    except StartRefused as refused:
        raise _invalid("start", refused.reason) from refused


def _check_params(
    request: Request, kind: str, params: dict[str, Any], wearer: dict[str, float]
) -> None:
    try:
        request.app.state.params_checker(kind, dict(params), wearer=wearer)
    except Exception as error:  # a checker's InvalidParameters becomes a 422; others propagate
        bad = invalid_field(error)
        if bad is None:
            raise
        raise _invalid(*bad) from error


# The write's check, built once (the route's statements bind only values): whether the
# patient is still the caller's, and how many jobs of the caller are queued or running.
_WRITE_CHECK = select(
    access.assigned(bindparam("user_id"), bindparam("patient_id")),
    select(func.count())
    .select_from(Job)
    .join(Job.motion_request)
    .where(
        MotionRequest.requested_by_id == bindparam("user_id"),
        Job.state.in_([JobState.QUEUED, JobState.RUNNING]),
    )
    .scalar_subquery(),
)
_INSERT_MOTION = insert(MotionRequest.__table__)
_INSERT_JOB = insert(Job.__table__)


def _check_write(session: Session, user: Caller, patient_id: int, limit: int) -> None:
    """In the write transaction: 404 unless the patient ``patient_id`` is still assigned to
    ``user``; :class:`TooManyJobs` beyond ``limit`` queued or running jobs of ``user``
    (OWASP API4). One statement for both."""
    if session.get_bind().dialect.name == "postgresql":  # SQLite: BEGIN IMMEDIATE serialises
        session.execute(
            text("SELECT pg_advisory_xact_lock(:space, :user)"),
            {"space": _PG_QUOTA_LOCK_SPACE, "user": user.id},
        )
    reached, active = session.execute(
        _WRITE_CHECK, {"user_id": user.id, "patient_id": patient_id}
    ).one()
    if not reached:
        raise NotFound("patient", patient_id)
    if active >= limit:
        raise TooManyJobs(active, limit)


def _queue_motion(
    db: Database,
    settings: Settings,
    request: Request,
    user: Caller,
    body: MotionCreate,
    wearer: dict[str, float],
) -> MotionPublic:
    """In the route's pool thread: the start pose, the parameter check, then the request
    and its job inserted in one write transaction (Core inserts: the rows are not read
    back, the answer is made from what was written)."""
    params = _start_params(request, user, dict(body.params))
    _check_params(request, body.type.value, params, wearer)
    with db.transaction("write") as session:
        _check_write(session, user, body.patient_id, settings.max_active_jobs_per_user)
        requested_at = utc_now()  # in the transaction, as the ORM default was
        motion_id = session.execute(
            _INSERT_MOTION,
            {
                "patient_id": body.patient_id,
                "type": body.type,
                "params": params,
                "requested_by_id": user.id,
                "requested_at": requested_at,
            },
        ).inserted_primary_key[0]
        job_id = session.execute(
            _INSERT_JOB, {"motion_request_id": motion_id, "state": JobState.QUEUED}
        ).inserted_primary_key[0]
    return MotionPublic(
        id=motion_id,
        patient_id=body.patient_id,
        type=body.type,
        params=params,
        requested_by=user.id,
        requested_at=requested_at,
        job_id=job_id,
        job_state=JobState.QUEUED,
    )


@router.post(
    "",
    status_code=201,
    responses={429: {"model": ErrorPublic, "description": "Too many queued or running jobs"}},
)
@reads_then_one_hop
async def create_motion(
    body: MotionCreate,
    user: Therapist,
    read: ReadSession,
    db: DatabaseDep,
    settings: SettingsDep,
    request: Request,
) -> MotionPublic:
    """Request a motion for one of the caller's patients; its job is queued at once.

    ``params`` are checked first by the solver's own parser (``Settings.params_checker``)
    with the patient as wearer: bad ones, and a ``body_weight_support`` too low for the
    patient (the message names the Table I actuator that binds), answer 422 naming the
    parameter, and nothing is queued. A user with ``max_active_jobs_per_user`` jobs queued
    or running gets 429. With ``start: "measured"`` the robot's joints are read from the
    hardware supervisor now and stored as ``start_joints_rad`` (503 when it does not
    answer; 422 on ``start`` when the robot does not stand on both soles).

    The patient (404 if not the caller's: no pose read for it) is read on the loop in the
    login's read transaction, which is closed before the hop, so the feasibility check and
    the write hold no read; the rest runs in one pool thread.
    """
    try:
        wearer = wearer_of(access.patient_rows_for(read.connection(), user, body.patient_id)[0])
    finally:
        read.close()
    return await route_hop(request, _queue_motion, db, settings, request, user, body, wearer)


@router.get("")
def list_motions(
    user: Therapist,
    session: ReadSession,
    patient_id: int | None = Query(None, ge=1, le=MAX_ID),
    limit: int = Query(100, ge=1, le=500),
) -> list[MotionPublic]:
    """The caller's patients' requests, newest first (optionally of one patient)."""
    query = (
        select(Job)
        .join(Job.motion_request)
        .options(contains_eager(Job.motion_request))
        .where(MotionRequest.patient_id.in_(access.assigned_patient_ids(user.id)))
    )
    if patient_id is not None:
        query = query.where(MotionRequest.patient_id == patient_id)
    jobs = session.scalars(query.order_by(MotionRequest.id.desc()).limit(limit))
    return [_public(job) for job in jobs]


@router.get("/{motion_id}")
def get_motion(motion_id: PathId, user: Therapist, session: ReadSession) -> MotionPublic:
    """One request."""
    return _public(_job_of(session, access.motion_for(session, user, motion_id).id))


@router.post("/{motion_id}/cancel")
@in_one_hop
def cancel_motion(motion_id: PathId, user: Therapist, db: DatabaseDep) -> JobPublic:
    """Cancel a request's job, as ``POST /jobs/{id}/cancel`` does (409 if finished)."""
    with db.transaction("write") as session:
        job = _job_of(session, access.motion_for(session, user, motion_id).id)
        claims.request_cancel(session, job)
        session.flush()
        return job_public(job)
