"""Job bodies."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from pydantic import BaseModel, ConfigDict

from server.models import JobState


class JobProgress(BaseModel):
    """The solver's last iteration report; ``fraction`` in [0, 1] when known."""

    iteration: int | None = None
    cost: float | None = None
    feasibility: float | None = None
    fraction: float | None = None


class JobPublic(BaseModel):
    """A job: ``error`` holds {type, message, field?, reason?, limit?, detail?} when failed."""

    model_config = ConfigDict(from_attributes=True)

    id: int
    motion_request_id: int
    state: JobState
    progress: JobProgress | None
    error: dict[str, Any] | None
    attempts: int
    cancel_requested: bool
    trajectory_id: int | None
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
