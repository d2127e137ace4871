"""Export of everything stored about one patient (GDPR-style data portability)."""

from __future__ import annotations

from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from server.models import Approval, Job, MotionRequest, Patient, TherapySession, Trajectory


def export_patient(session: Session, patient: Patient) -> dict[str, Any]:
    """The patient's record, requests, jobs, trajectory metadata, approvals and sessions."""
    motions = session.scalars(select(MotionRequest).where(MotionRequest.patient_id == patient.id))
    motion_rows = list(motions)
    jobs = session.scalars(
        select(Job).where(Job.motion_request_id.in_([m.id for m in motion_rows]))
    )
    trajectories = list(
        session.scalars(select(Trajectory).where(Trajectory.patient_id == patient.id))
    )
    approvals = session.scalars(
        select(Approval).where(Approval.trajectory_id.in_([t.id for t in trajectories]))
    )
    sessions = session.scalars(
        select(TherapySession).where(TherapySession.patient_id == patient.id)
    )
    return {
        "patient": {
            "id": patient.id,
            "code": patient.code,
            "height_m": patient.height_m,
            "body_mass_kg": patient.body_mass_kg,
            "created_at": patient.created_at.isoformat(),
        },
        "motion_requests": [
            {
                "id": m.id,
                "type": m.type.value,
                "params": m.params,
                "requested_at": m.requested_at.isoformat(),
            }
            for m in motion_rows
        ],
        "jobs": [{"id": j.id, "state": j.state.value, "error": j.error} for j in jobs],
        "trajectories": [
            {
                "id": t.id,
                "content_hash": t.content_hash,
                "summary": t.summary,
                "validation": t.validation,
            }
            for t in trajectories
        ],
        "approvals": [
            {
                "id": a.id,
                "trajectory_id": a.trajectory_id,
                "content_hash": a.content_hash,
                "approved_at": a.approved_at.isoformat(),
            }
            for a in approvals
        ],
        "sessions": [
            {"id": s.id, "trajectory_id": s.trajectory_id, "state": s.state.value} for s in sessions
        ],
    }
