"""Object-level authorisation: which patients, jobs and trajectories a user may reach.

Therapists reach the objects of the patients assigned to them; engineers reach jobs and
trajectories of everyone (pseudonymous data, for diagnosing solves). Anything out of
reach answers 404, exactly like an unknown id, so ids of others' patients leak nothing.
"""

from __future__ import annotations

from sqlalchemy import Select, exists, select
from sqlalchemy.orm import Session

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


def is_assigned(session: Session, user: User, patient_id: int) -> bool:
    """Whether ``user`` is one of the therapists of patient ``patient_id``."""
    return bool(
        session.scalar(
            select(
                exists().where(
                    patient_therapists.c.patient_id == patient_id,
                    patient_therapists.c.user_id == user.id,
                )
            )
        )
    )


def assigned_patient_ids(user: User) -> Select[tuple[int]]:
    """Subquery of the ids of the patients assigned to ``user``."""
    return select(patient_therapists.c.patient_id).where(patient_therapists.c.user_id == user.id)


def _reaches(session: Session, user: User, patient_id: int, *, engineers: bool) -> bool:
    if user.role == Role.THERAPIST:
        return is_assigned(session, user, patient_id)
    return engineers and user.role == Role.ENGINEER


def patient_for(session: Session, user: User, patient_id: int) -> Patient:
    """Patient ``patient_id`` if assigned to ``user``."""
    patient = session.get(Patient, patient_id)
    if patient is None or not _reaches(session, user, patient_id, engineers=False):
        raise NotFound("patient", patient_id)
    return patient


def motion_for(session: Session, user: User, motion_id: int) -> MotionRequest:
    """Motion request ``motion_id`` if its patient is assigned to ``user``."""
    motion = session.get(MotionRequest, motion_id)
    if motion is None or not _reaches(session, user, motion.patient_id, engineers=False):
        raise NotFound("motion request", motion_id)
    return motion


def job_for(session: Session, user: User, job_id: int) -> Job:
    """Job ``job_id`` if ``user`` reaches its patient (engineers reach all)."""
    job = session.get(Job, job_id)
    if job is None or not _reaches(session, user, job.motion_request.patient_id, engineers=True):
        raise NotFound("job", job_id)
    return job


def trajectory_for(
    session: Session, user: User, trajectory_id: int, *, engineers: bool = True
) -> Trajectory:
    """Trajectory ``trajectory_id`` if ``user`` reaches its patient."""
    trajectory = session.get(Trajectory, trajectory_id)
    if trajectory is None or not _reaches(
        session, user, trajectory.patient_id, engineers=engineers
    ):
        raise NotFound("trajectory", trajectory_id)
    return trajectory


def therapy_session_for(
    session: Session, user: User, session_id: int, *, engineers: bool = False
) -> TherapySession:
    """Therapy session ``session_id`` if its patient is assigned to ``user`` (or, with
    ``engineers``, the user is an engineer: the pseudonymous technical exports)."""
    therapy = session.get(TherapySession, session_id)
    if therapy is None or not _reaches(session, user, therapy.patient_id, engineers=engineers):
        raise NotFound("session", session_id)
    return therapy
