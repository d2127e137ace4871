"""Patients: therapists see and create their own; admins assign therapists."""

from __future__ import annotations

from collections.abc import Iterable
from itertools import groupby
from operator import attrgetter
from typing import Any

from fastapi import APIRouter
from sqlalchemy import Row, select
from sqlalchemy.exc import IntegrityError

from server.api import access
from server.api.deps import Admin, DatabaseDep, ReadSession, SettingsDep, Therapist
from server.api.one_hop import in_one_hop
from server.api.schemas.common import ERROR_RESPONSES, PathId
from server.api.schemas.patients import PatientCreate, PatientPublic, TherapistAssignment
from server.audit import chain
from server.errors import Conflict, InvalidInput, NotFound
from server.models import Patient, Role, TherapySession, User
from server.patient_export import export_patient
from server.reports.can_log import can_log_path

router = APIRouter(prefix="/patients", tags=["patients"], responses=ERROR_RESPONSES)


def to_public(patient: Patient) -> PatientPublic:
    """The public view of ``patient``."""
    return _public(patient, sorted(t.id for t in patient.therapists))


def rows_public(rows: Iterable[Row]) -> list[PatientPublic]:
    """The public views of patients read as :func:`server.api.access.patient_rows_for`
    rows: one row per therapist, by patient and therapist."""
    return [
        _public(first, [first.therapist_id, *(row.therapist_id for row in rest)])
        for _, (first, *rest) in groupby(rows, key=attrgetter("id"))
    ]


def _public(patient: Patient | Row, therapist_ids: list[int]) -> PatientPublic:
    return PatientPublic(
        id=patient.id,
        code=patient.code,
        height_m=patient.height_m,
        body_mass_kg=patient.body_mass_kg,
        created_at=patient.created_at,
        therapist_ids=therapist_ids,
    )


@router.get("")
async def list_patients(user: Therapist, session: ReadSession) -> list[PatientPublic]:
    """The caller's patients."""
    return rows_public(access.assigned_patient_rows(session.connection(), user))


@router.post("", status_code=201)
@in_one_hop
def create_patient(body: PatientCreate, user: Therapist, db: DatabaseDep) -> PatientPublic:
    """Register a patient, assigned to the caller."""
    try:
        with db.transaction("write") as session:
            patient = Patient(**body.model_dump(), created_by_id=user.id)
            patient.therapists.append(session.get(User, user.id))
            session.add(patient)
            session.flush()
            public = to_public(patient)
    except IntegrityError as error:
        raise Conflict(f"patient code {body.code!r} exists", field="code") from error
    return public


@router.get("/{patient_id}")
async def get_patient(patient_id: PathId, user: Therapist, session: ReadSession) -> PatientPublic:
    """One of the caller's patients."""
    (patient,) = rows_public(access.patient_rows_for(session.connection(), user, patient_id))
    return patient


@router.put("/{patient_id}/therapists")
@in_one_hop
def assign_therapists(
    patient_id: PathId, body: TherapistAssignment, admin: Admin, db: DatabaseDep
) -> PatientPublic:
    """Set the therapists of a patient (audited as a configuration change)."""
    with db.transaction("durable") as session:
        patient = session.get(Patient, patient_id)
        if patient is None:
            raise NotFound("patient", patient_id)
        user_ids = list(dict.fromkeys(body.user_ids))
        therapists = [session.get(User, user_id) for user_id in user_ids]
        for user_id, therapist in zip(user_ids, therapists, strict=True):
            if therapist is None or therapist.role != Role.THERAPIST:
                raise InvalidInput(f"user {user_id} is not a therapist", field="user_ids")
        patient.therapists = therapists
        chain.append(
            session,
            "patient.assign",
            actor=admin,
            target=f"patient:{patient_id}",
            details={"therapist_ids": sorted(t.id for t in therapists)},
        )
        session.flush()
        return to_public(patient)


@router.get("/{patient_id}/export")
@in_one_hop
def export(patient_id: PathId, user: Therapist, db: DatabaseDep) -> dict[str, Any]:
    """Everything stored about one patient, as JSON (data portability); audited."""
    with db.transaction("durable") as session:
        exported = export_patient(session, access.patient_for(session, user, patient_id))
        chain.append(session, "patient.export", actor=user, target=f"patient:{patient_id}")
    return exported


@router.delete("/{patient_id}", status_code=204)
@in_one_hop
def delete_patient(
    patient_id: PathId, user: Therapist, db: DatabaseDep, settings: SettingsDep
) -> None:
    """Erase a patient and everything derived (requests, jobs, trajectories, sessions, logs,
    the sessions' CAN logs); the audit trail keeps its pseudonymous entries."""
    with db.transaction("durable") as session:
        patient = access.patient_for(session, user, patient_id)
        session_ids = session.scalars(
            select(TherapySession.id).where(TherapySession.patient_id == patient_id)
        ).all()
        chain.append(session, "patient.delete", actor=user, target=f"patient:{patient_id}")
        session.delete(patient)
    for session_id in session_ids:  # after the commit: a rolled-back delete keeps its files
        can_log_path(settings.data_dir, session_id).unlink(missing_ok=True)
