"""Object-level authorisation: which patients, jobs and trajectories a user may reach.

Therapists reach the objects of the patients assigned to them; engineers reach jobs and
trajectories of everyone (pseudonymous data, for diagnosing solves). Anything out of
reach answers 404, exactly like an unknown id, so ids of others' patients leak nothing.
A therapist's object and its assignment are read in one statement (the object's row only
where the assignment exists).
"""

from __future__ import annotations

from typing import Protocol, TypeVar

from sqlalchemy import ColumnElement, Connection, Exists, Row, Select, bindparam, exists, select
from sqlalchemy.orm import Session, joinedload

from server.errors import NotFound
from server.models import (
    Job,
    MotionRequest,
    Patient,
    Role,
    TherapySession,
    Trajectory,
    User,
    patient_therapists,
)

T = TypeVar("T")


class Reacher(Protocol):
    """Who asks: a request's caller (``server.api.login.Caller``) or an account (``User``)."""

    @property
    def id(self) -> int: ...

    @property
    def role(self) -> Role: ...


def assigned(user_id: ColumnElement[int] | int, patient_id: ColumnElement[int] | int) -> Exists:
    """SQL condition: the user ``user_id`` is one of the therapists of the patient
    ``patient_id`` (either may be a bound parameter of a statement built once)."""
    return exists().where(
        patient_therapists.c.patient_id == patient_id, patient_therapists.c.user_id == user_id
    )


def is_assigned(session: Session, user: Reacher, patient_id: int) -> bool:
    """Whether ``user`` is one of the therapists of patient ``patient_id``."""
    return bool(session.scalar(select(assigned(user.id, patient_id))))


def assigned_patient_ids(user_id: ColumnElement[int] | int) -> Select[tuple[int]]:
    """Subquery of the ids of the patients assigned to the user ``user_id`` (a bound
    parameter of a statement built once, or a value)."""
    return select(patient_therapists.c.patient_id).where(patient_therapists.c.user_id == user_id)


def _reached(
    session: Session,
    user: Reacher,
    query: Select[tuple[T]],
    patient_id: ColumnElement[int],
    object_id: int,
    *,
    engineers: bool,
) -> T | None:
    """The object of ``query`` (one row: its id is ``object_id``) if ``user`` reaches its
    patient ``patient_id``: for a therapist one statement, the object and the assignment
    together; for an engineer (with ``engineers``) the object; for anyone else None, as
    for an unknown id."""
    if user.role == Role.THERAPIST:
        return session.scalars(query.where(assigned(user.id, patient_id))).unique().one_or_none()
    if engineers and user.role == Role.ENGINEER:
        return session.scalars(query).unique().one_or_none()
    return None


# A therapist's patient and job, the console's most frequent reads (and the patient check of
# POST /motions), as statements built once: building one costs more than running it.
_THERAPISTS_PATIENT = select(Patient).where(
    Patient.id == bindparam("object_id"), assigned(bindparam("user_id"), Patient.id)
)
_THERAPISTS_JOB = (
    select(Job)
    .join(Job.motion_request)
    .where(
        Job.id == bindparam("object_id"),
        assigned(bindparam("user_id"), MotionRequest.patient_id),
    )
)


# A patient's therapists loaded with it in its statement: their ids, never password hashes
THERAPIST_IDS = joinedload(Patient.therapists).load_only(User.id)
# GET /patients/{id}: the patient with its therapists, one statement
_THERAPISTS_PATIENT_WITH_THERAPISTS = _THERAPISTS_PATIENT.options(THERAPIST_IDS)


def _therapists(
    session: Session, query: Select[tuple[T]], user: Reacher, object_id: int
) -> T | None:
    """The object of the prebuilt ``query`` with id ``object_id`` if its patient is assigned
    to ``user``, a therapist."""
    params = {"object_id": object_id, "user_id": user.id}
    return session.scalars(query, params).unique().one_or_none()


def patient_for(
    session: Session, user: Reacher, patient_id: int, *, with_therapists: bool = False
) -> Patient:
    """Patient ``patient_id`` if assigned to ``user`` (with ``with_therapists``: its
    therapists loaded in the same statement)."""
    if user.role == Role.THERAPIST:
        query = _THERAPISTS_PATIENT_WITH_THERAPISTS if with_therapists else _THERAPISTS_PATIENT
        patient = _therapists(session, query, user, patient_id)
    else:
        query = select(Patient).where(Patient.id == patient_id)
        if with_therapists:
            query = query.options(THERAPIST_IDS)
        patient = _reached(session, user, query, Patient.id, patient_id, engineers=False)
    if patient is None:
        raise NotFound("patient", patient_id)
    return patient


def motion_for(session: Session, user: Reacher, motion_id: int) -> MotionRequest:
    """Motion request ``motion_id`` if its patient is assigned to ``user``."""
    query = select(MotionRequest).where(MotionRequest.id == motion_id)
    motion = _reached(session, user, query, MotionRequest.patient_id, motion_id, engineers=False)
    if motion is None:
        raise NotFound("motion request", motion_id)
    return motion


def job_for(session: Session, user: Reacher, job_id: int) -> Job:
    """Job ``job_id`` if ``user`` reaches its patient (engineers reach all)."""
    if user.role == Role.THERAPIST:  # the patient is the motion request's
        job = _therapists(session, _THERAPISTS_JOB, user, job_id)
    else:
        query = select(Job).where(Job.id == job_id)
        job = _reached(session, user, query, MotionRequest.patient_id, job_id, engineers=True)
    if job is None:
        raise NotFound("job", job_id)
    return job


_JOBS, _MOTIONS = Job.__table__, MotionRequest.__table__
# A job's row as GET /jobs/{id} answers it, the console's most frequent poll: its columns
# and its trajectory's id (the model's column property), as Core rows (no ORM instance).
_JOB_ROW = select(
    *_JOBS.c, Job.__mapper__.column_attrs["trajectory_id"].expression.element.label("trajectory_id")
).where(_JOBS.c.id == bindparam("object_id"))
_THERAPISTS_JOB_ROW = _JOB_ROW.join_from(
    _JOBS, _MOTIONS, _JOBS.c.motion_request_id == _MOTIONS.c.id
).where(assigned(bindparam("user_id"), _MOTIONS.c.patient_id))


def job_row_for(connection: Connection, user: Reacher, job_id: int) -> Row:
    """:func:`job_for`'s job as a Core row of its columns and ``trajectory_id``."""
    params = {"object_id": job_id, "user_id": user.id}
    row = None
    if user.role == Role.THERAPIST:
        row = connection.execute(_THERAPISTS_JOB_ROW, params).first()
    elif user.role == Role.ENGINEER:
        row = connection.execute(_JOB_ROW, params).first()
    if row is None:
        raise NotFound("job", job_id)
    return row


def trajectory_for(
    session: Session, user: Reacher, trajectory_id: int, *, engineers: bool = True
) -> Trajectory:
    """Trajectory ``trajectory_id`` if ``user`` reaches its patient."""
    query = select(Trajectory).where(Trajectory.id == trajectory_id)
    trajectory = _reached(
        session, user, query, Trajectory.patient_id, trajectory_id, engineers=engineers
    )
    if trajectory is None:
        raise NotFound("trajectory", trajectory_id)
    return trajectory


def therapy_session_for(
    session: Session, user: Reacher, session_id: int, *, engineers: bool = False
) -> TherapySession:
    """Therapy session ``session_id`` if its patient is assigned to ``user`` (or, with
    ``engineers``, the user is an engineer: the pseudonymous technical exports)."""
    query = select(TherapySession).where(TherapySession.id == session_id)
    therapy = _reached(
        session, user, query, TherapySession.patient_id, session_id, engineers=engineers
    )
    if therapy is None:
        raise NotFound("session", session_id)
    return therapy
