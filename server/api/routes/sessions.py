"""Therapy sessions: scheduling an approved trajectory, listing, and the session logs."""

from __future__ import annotations

from fastapi import APIRouter, Query
from sqlalchemy import select

from server import approvals
from server.api import access
from server.api.deps import DatabaseDep, ReadSession, Therapist
from server.api.one_hop import in_one_hop
from server.api.schemas.common import ERROR_RESPONSES, MAX_ID, PathId
from server.api.schemas.sessions import (
    LogBatchPublic,
    SessionCreate,
    SessionLogsPublic,
    SessionPublic,
)
from server.models import TherapySession
from server.session_logs import read_batches

router = APIRouter(prefix="/sessions", tags=["sessions"], responses=ERROR_RESPONSES)


@router.get("")
def list_sessions(
    user: Therapist,
    session: ReadSession,
    patient_id: int | None = Query(None, ge=1, le=MAX_ID),
    limit: int = Query(100, ge=1, le=500),
) -> list[SessionPublic]:
    """The caller's patients' sessions, newest first."""
    query = select(TherapySession).where(
        TherapySession.patient_id.in_(access.assigned_patient_ids(user.id))
    )
    if patient_id is not None:
        query = query.where(TherapySession.patient_id == patient_id)
    rows = session.scalars(query.order_by(TherapySession.id.desc()).limit(limit))
    return [SessionPublic.model_validate(s) for s in rows]


@router.post("", status_code=201)
@in_one_hop
def create_session(body: SessionCreate, user: Therapist, db: DatabaseDep) -> SessionPublic:
    """Schedule a trajectory; it must be approved at its current content hash (409 if not)."""
    with db.transaction("write") as session:
        trajectory = access.trajectory_for(session, user, body.trajectory_id, engineers=False)
        approval = approvals.require_approval(session, trajectory, field="trajectory_id")
        therapy = TherapySession(
            patient_id=trajectory.patient_id,
            trajectory_id=trajectory.id,
            approval_id=approval.id,
            scheduled_for=body.scheduled_for,
            notes=body.notes,
            created_by_id=user.id,
        )
        session.add(therapy)
        session.flush()
        return SessionPublic.model_validate(therapy)


@router.get("/{session_id}")
def get_session(session_id: PathId, user: Therapist, session: ReadSession) -> SessionPublic:
    """One session."""
    return SessionPublic.model_validate(access.therapy_session_for(session, user, session_id))


@router.get("/{session_id}/logs")
def get_logs(
    session_id: PathId,
    user: Therapist,
    session: ReadSession,
    after_seq: int = Query(-1, ge=-1, le=MAX_ID),
    limit: int = Query(50, ge=1, le=500),
) -> SessionLogsPublic:
    """A page of the session's reference vs measured samples, as written by the supervisor."""
    access.therapy_session_for(session, user, session_id)
    batches = read_batches(session, session_id, after_seq=after_seq, limit=limit)
    return SessionLogsPublic(
        session_id=session_id,
        batches=[
            LogBatchPublic(
                batch_seq=row.batch_seq,
                t_start_s=row.t_start_s,
                period_s=row.period_s,
                channels=row.channels,
                reference=reference,
                measured=measured,
            )
            for row, reference, measured in batches
        ],
        next_after_seq=batches[-1][0].batch_seq if len(batches) == limit else None,
    )
