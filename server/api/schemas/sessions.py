"""Therapy session and session log bodies."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel, ConfigDict, Field

from server.api.schemas.common import ObjectId, RequestDatetime, StrictModel
from server.models import SessionState


class SessionCreate(StrictModel):
    """Schedule an approved trajectory; its patient is the trajectory's."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={"examples": [{"trajectory_id": 1, "notes": "first stand-up"}]},
    )

    trajectory_id: ObjectId
    scheduled_for: RequestDatetime | None = None
    notes: str = Field("", max_length=500)


class SessionPublic(BaseModel):
    """A therapy session."""

    model_config = ConfigDict(from_attributes=True)

    id: int
    patient_id: int
    trajectory_id: int
    approval_id: int
    state: SessionState
    scheduled_for: datetime | None
    notes: str
    created_at: datetime
    started_at: datetime | None
    ended_at: datetime | None
    end_reason: str | None


class LogBatchPublic(BaseModel):
    """One batch of samples: row i is at ``t_start_s + i * period_s`` [s]."""

    batch_seq: int
    t_start_s: float
    period_s: float
    channels: list[str]
    reference: list[list[float]]
    measured: list[list[float]]


class SessionLogsPublic(BaseModel):
    """A page of a session's log batches, in ``batch_seq`` order."""

    session_id: int
    batches: list[LogBatchPublic]
    next_after_seq: int | None
