"""Trajectory and approval bodies."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict, Field

from server.api.schemas.common import StrictModel


class ApprovalCreate(StrictModel):
    """Approve the trajectory whose file has exactly this SHA-256 (the one reviewed)."""

    content_hash: str = Field(pattern=r"^[0-9a-f]{64}$")


class ApprovalPublic(BaseModel):
    """A recorded approval."""

    model_config = ConfigDict(from_attributes=True)

    id: int
    trajectory_id: int
    approved_by_id: int | None
    approved_at: datetime
    content_hash: str


class TrajectoryPublic(BaseModel):
    """Summary, validation and approval state of a trajectory.

    ``approved`` is true only while an approval's hash equals the SHA-256 of the stored file.
    """

    id: int
    job_id: int
    patient_id: int
    content_hash: str
    size_bytes: int
    summary: dict[str, Any]
    validation: dict[str, Any]
    validation_passed: bool
    approved: bool
    approval: ApprovalPublic | None
    created_at: datetime


class SeriesPublic(BaseModel):
    """Downsampled plot series: name -> samples (``t`` in [s])."""

    trajectory_id: int
    series: dict[str, list[float]]
