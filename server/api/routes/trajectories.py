"""Trajectories: summary, validation, plot series, the file, and approval."""

from __future__ import annotations

from fastapi import APIRouter, Response
from sqlalchemy.orm import Session

from server import approvals
from server.api import access
from server.api.deps import DatabaseDep, ReadSession, Therapist, TherapistOrEngineer
from server.api.one_hop import in_one_hop
from server.api.schemas.common import ERROR_RESPONSES, PathId
from server.api.schemas.trajectories import (
    ApprovalCreate,
    ApprovalPublic,
    SeriesPublic,
    TrajectoryPublic,
)
from server.models import Trajectory
from server.storage.series import unpack_series

router = APIRouter(prefix="/trajectories", tags=["trajectories"], responses=ERROR_RESPONSES)


def _public(session: Session, trajectory: Trajectory) -> TrajectoryPublic:
    digest = approvals.file_sha256(trajectory)
    approval = approvals.current_approval(session, trajectory, digest)
    return TrajectoryPublic(
        id=trajectory.id,
        job_id=trajectory.job_id,
        patient_id=trajectory.patient_id,
        content_hash=digest,
        size_bytes=len(trajectory.file),
        summary=trajectory.summary,
        validation=trajectory.validation,
        validation_passed=trajectory.validation_passed,
        approved=approval is not None,
        approval=ApprovalPublic.model_validate(approval) if approval else None,
        created_at=trajectory.created_at,
    )


@router.get("/{trajectory_id}")
def get_trajectory(
    trajectory_id: PathId, user: TherapistOrEngineer, session: ReadSession
) -> TrajectoryPublic:
    """Summary (converged, iterations, solve time [s], cost, backend), validation, approval."""
    return _public(session, access.trajectory_for(session, user, trajectory_id))


@router.get("/{trajectory_id}/series")
def get_series(
    trajectory_id: PathId, user: TherapistOrEngineer, session: ReadSession
) -> SeriesPublic:
    """The downsampled time series for plots."""
    trajectory = access.trajectory_for(session, user, trajectory_id)
    return SeriesPublic(trajectory_id=trajectory.id, series=unpack_series(trajectory.series))


@router.get(
    "/{trajectory_id}/file",
    response_class=Response,
    responses={200: {"content": {"application/octet-stream": {}}, "description": "The file"}},
)
def get_file(trajectory_id: PathId, user: TherapistOrEngineer, session: ReadSession) -> Response:
    """The solver's trajectory file, byte for byte; ``X-Content-SHA256`` is its hash."""
    trajectory = access.trajectory_for(session, user, trajectory_id)
    digest = approvals.file_sha256(trajectory)
    return Response(
        trajectory.file,
        media_type="application/octet-stream",
        headers={
            "X-Content-SHA256": digest,
            "ETag": f'"{digest}"',
            "Content-Disposition": f'attachment; filename="trajectory-{trajectory.id}.bin"',
        },
    )


@router.post("/{trajectory_id}/approval", status_code=201)
@in_one_hop
def approve(
    trajectory_id: PathId, body: ApprovalCreate, user: Therapist, db: DatabaseDep
) -> ApprovalPublic:
    """Approve the trajectory as reviewed: ``content_hash`` must be the file's current hash
    and the solver's validation must have passed. Recorded durably and audited.
    """
    with db.transaction("durable") as session:
        trajectory = access.trajectory_for(session, user, trajectory_id, engineers=False)
        approval = approvals.approve(session, trajectory, user, body.content_hash)
        return ApprovalPublic.model_validate(approval)
