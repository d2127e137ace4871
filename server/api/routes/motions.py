"""Motion requests: creating one queues its job."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Query, Request
from fastapi.exceptions import RequestValidationError
from sqlalchemy import func, select, text
from sqlalchemy.orm import Session, contains_eager

from server.api import access
from server.api.deps import DatabaseDep, ReadSession, SettingsDep, Therapist
from server.api.one_hop import in_one_hop
from server.api.routes.jobs import job_public
from server.api.schemas.common import ERROR_RESPONSES, MAX_ID, ErrorPublic, PathId
from server.api.schemas.jobs import JobPublic
from server.api.schemas.motions import MotionCreate, MotionPublic
from server.db.sessions import Database
from server.errors import SupervisorUnavailable, TooManyJobs
from server.models import Job, JobState, MotionRequest, User
from server.motion_params import invalid_field
from server.motion_start import StartRefused, wants_measured_start, with_measured_start
from server.queue import claims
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


def _start_params(request: Request, user: User, params: dict[str, Any]) -> dict[str, Any]:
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


def _wearer_of(db: Database, user: User, patient_id: int) -> dict[str, float]:
    """The patient's wearer (404 if not the caller's patient), read before the write
    transaction so the feasibility check holds no lock."""
    with db.transaction("read") as session:
        return access.patient_for(session, user, patient_id).wearer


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


def _check_job_quota(session: Session, user: User, limit: int) -> None:
    """Refuse a job beyond ``limit`` queued or running ones of ``user`` (OWASP API4)."""
    if session.get_bind().dialect.name == "postgresql":  # SQLite: BEGIN IMMEDIATE serialises
        session.execute(
            text("SELECT pg_advisory_xact_lock(:space, :user)"),
            {"space": _PG_QUOTA_LOCK_SPACE, "user": user.id},
        )
    active = session.scalar(
        select(func.count())
        .select_from(Job)
        .join(Job.motion_request)
        .where(
            MotionRequest.requested_by_id == user.id,
            Job.state.in_([JobState.QUEUED, JobState.RUNNING]),
        )
    )
    if active >= limit:
        raise TooManyJobs(active, limit)


@router.post(
    "",
    status_code=201,
    responses={429: {"model": ErrorPublic, "description": "Too many queued or running jobs"}},
)
@in_one_hop
def create_motion(
    body: MotionCreate, user: Therapist, db: DatabaseDep, settings: SettingsDep, request: Request
) -> MotionPublic:
    """Request a motion for one of the caller's patients; its job is queued at once.

    ``params`` are checked first by the solver's own parser (``Settings.params_checker``)
    with the patient as wearer: bad ones, and a ``body_weight_support`` too low for the
    patient (the message names the Table I actuator that binds), answer 422 naming the
    parameter, and nothing is queued. A user with ``max_active_jobs_per_user`` jobs queued
    or running gets 429. With ``start: "measured"`` the robot's joints are read from the
    hardware supervisor now and stored as ``start_joints_rad`` (503 when it does not
    answer; 422 on ``start`` when the robot does not stand on both soles).
    """
    wearer = _wearer_of(db, user, body.patient_id)  # no pose read for a patient not theirs
    params = _start_params(request, user, dict(body.params))
    _check_params(request, body.type.value, params, wearer)
    with db.transaction("write") as session:
        access.patient_for(session, user, body.patient_id)
        _check_job_quota(session, user, settings.max_active_jobs_per_user)
        motion = MotionRequest(
            patient_id=body.patient_id, type=body.type, params=params, requested_by_id=user.id
        )
        session.add(motion)
        session.flush()
        job = Job(motion_request=motion)
        session.add(job)
        session.flush()
        return _public(job)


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
        .where(MotionRequest.patient_id.in_(access.assigned_patient_ids(user)))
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
