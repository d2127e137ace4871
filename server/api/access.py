"""Object-level authorisation: which patients, jobs and trajectories a user may reach.

Therapists reach the objects of the patients assigned to them; engineers reach jobs and
trajectories of everyone (pseudonymous data, for diagnosing solves). Anything out of
reach answers 404, exactly like an unknown id, so ids of others' patients leak nothing.
A therapist's object and its assignment are read in one statement (the object's row only
where the assignment exists); the console's polls read rows (Core), and a write that needs
a patient or a job as an ORM object loads it by id after that same check.
"""

from __future__ import annotations

from typing import Protocol, TypeVar

from sqlalchemy import ColumnElement, Connection, Exists, Row, Select, bindparam, exists, select
from sqlalchemy.orm import Session

from server.errors import NotFound
from server.models import (
    Job,
    MotionRequest,
    Patient,
    Role,
    TherapySession,
    Trajectory,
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


_PATIENTS = Patient.__table__
_THERAPIST = patient_therapists.alias("therapist")
# A patient as its therapists see it, as Core rows (no ORM instances; the console polls
# these): its public columns and one of its therapists' ids per row, by patient and
# therapist. A therapist's patient always has a row (the therapist's own assignment).
_PATIENT_ROWS = (
    select(
        _PATIENTS.c.id,
        _PATIENTS.c.code,
        _PATIENTS.c.height_m,
        _PATIENTS.c.body_mass_kg,
        _PATIENTS.c.created_at,
        _THERAPIST.c.user_id.label("therapist_id"),
    )
    .join_from(_PATIENTS, _THERAPIST, _THERAPIST.c.patient_id == _PATIENTS.c.id)
    .order_by(_PATIENTS.c.id, _THERAPIST.c.user_id)
)
_THERAPISTS_PATIENT_ROWS = _PATIENT_ROWS.where(
    _PATIENTS.c.id == bindparam("object_id"), assigned(bindparam("user_id"), _PATIENTS.c.id)
)
_CALLERS_PATIENT_ROWS = _PATIENT_ROWS.where(
    _PATIENTS.c.id.in_(assigned_patient_ids(bindparam("user_id")))
)


def patient_rows_for(connection: Connection, user: Reacher, patient_id: int) -> list[Row]:
    """Patient ``patient_id`` if assigned to ``user`` as ``_PATIENT_ROWS`` rows (one per
    therapist)."""
    rows: list[Row] = []
    if user.role == Role.THERAPIST:
        params = {"object_id": patient_id, "user_id": user.id}
        rows = list(connection.execute(_THERAPISTS_PATIENT_ROWS, params))
    if not rows:
        raise NotFound("patient", patient_id)
    return rows


def patient_for(session: Session, user: Reacher, patient_id: int) -> Patient:
    """:func:`patient_rows_for`'s patient as an ORM object (for a write or an export): the
    check, then the object by id (NotFound too if it went in between, which PostgreSQL's
    READ COMMITTED allows)."""
    patient_rows_for(session.connection(), user, patient_id)
    return _still_there(session.get(Patient, patient_id), "patient", patient_id)


def assigned_patient_rows(connection: Connection, user: Reacher) -> list[Row]:
    """The patients assigned to ``user`` as ``_PATIENT_ROWS`` rows, by patient id."""
    return list(connection.execute(_CALLERS_PATIENT_ROWS, {"user_id": user.id}))


def motion_for(session: Session, user: Reacher, motion_id: int) -> MotionRequest:
    """Motion request ``motion_id`` if its patient is assigned to ``user``."""
    query = select(MotionRequest).where(MotionRequest.id == motion_id)
    motion = _reached(session, user, query, MotionRequest.patient_id, motion_id, engineers=False)
    if motion is None:
        raise NotFound("motion request", motion_id)
    return motion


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
    """Job ``job_id`` if ``user`` reaches its patient (engineers reach all), as a Core row
    of its columns and ``trajectory_id``."""
    params = {"object_id": job_id, "user_id": user.id}
    row = None
    if user.role == Role.THERAPIST:
        row = connection.execute(_THERAPISTS_JOB_ROW, params).first()
    elif user.role == Role.ENGINEER:
        row = connection.execute(_JOB_ROW, params).first()
    if row is None:
        raise NotFound("job", job_id)
    return row


def job_for(session: Session, user: Reacher, job_id: int) -> Job:
    """:func:`job_row_for`'s job as an ORM object (for a write), as :func:`patient_for`."""
    job_row_for(session.connection(), user, job_id)
    return _still_there(session.get(Job, job_id), "job", job_id)


def _still_there(found: T | None, kind: str, object_id: int) -> T:
    if found is None:
        raise NotFound(kind, object_id)
    return found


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
