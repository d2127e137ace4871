"""Export of everything stored about one patient (GDPR-style data portability).

The JSON holds the records and, per session, its clinical data: times, outcome, the
supervisor's audited events and the extent of its logs, with the addresses of the files
that carry the rest (the report, the samples as CSV and MCAP, the raw CAN log;
docs/reports.md).
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from server.models import (
    Approval,
    AuditEntry,
    Job,
    MotionRequest,
    Patient,
    SessionLog,
    TherapySession,
    Trajectory,
)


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
        "sessions": [_session(session, s) for s in sessions],
    }


def _iso(value: datetime | None) -> str | None:
    return value.isoformat() if value is not None else None


def _session(session: Session, therapy: TherapySession) -> dict[str, Any]:
    """One session's clinical record and where its files are served."""
    batches, rows = session.execute(
        select(func.count(SessionLog.id), func.coalesce(func.sum(SessionLog.n_samples), 0)).where(
            SessionLog.session_id == therapy.id
        )
    ).one()
    events = session.scalars(
        select(AuditEntry)
        .where(
            AuditEntry.target == f"session:{therapy.id}",
            AuditEntry.action.startswith("supervisor."),
        )
        .order_by(AuditEntry.id)
    )
    base = f"/api/v1/sessions/{therapy.id}"
    return {
        "id": therapy.id,
        "trajectory_id": therapy.trajectory_id,
        "approval_id": therapy.approval_id,
        "state": therapy.state.value,
        "scheduled_for": _iso(therapy.scheduled_for),
        "notes": therapy.notes,
        "started_at": _iso(therapy.started_at),
        "ended_at": _iso(therapy.ended_at),
        "end_reason": therapy.end_reason,
        "events": [
            {"at": e.at.isoformat(), "action": e.action, "actor": e.actor, "details": e.details}
            for e in events
        ],
        "logs": {"batches": int(batches), "rows": int(rows)},
        "files": {
            "report": f"{base}/report.pdf",
            "csv": f"{base}/export.csv",
            "mcap": f"{base}/export.mcap",
            "can_log": f"{base}/can.blf",
        },
    }
