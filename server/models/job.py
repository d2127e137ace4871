"""Solver jobs: the queue row a worker claims with a lease."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Any

from sqlalchemy import JSON, Boolean, Enum, ForeignKey, Index, Integer, String, select
from sqlalchemy.orm import Mapped, column_property, mapped_column, relationship

from server.db.base import Base
from server.db.types import UTCDateTime, utc_now
from server.models.motion_request import MotionRequest
from server.models.trajectory import Trajectory


class JobState(StrEnum):
    """Life of a job: queued -> running -> one of the three terminal states."""

    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"

    @property
    def terminal(self) -> bool:
        """Whether the job will never change state again."""
        return self in (JobState.SUCCEEDED, JobState.FAILED, JobState.CANCELLED)


class Job(Base):
    """A queued solve.

    ``lease_token`` identifies one claim: a worker writes only while its token is the one
    stored, so a worker presumed dead can never overwrite its successor's result.
    """

    __tablename__ = "jobs"
    __table_args__ = (Index("ix_jobs_state_id", "state", "id"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    motion_request_id: Mapped[int] = mapped_column(
        ForeignKey("motion_requests.id", ondelete="CASCADE"), unique=True
    )
    state: Mapped[JobState] = mapped_column(
        Enum(JobState, name="job_state", values_callable=lambda e: [m.value for m in e]),
        default=JobState.QUEUED,
    )
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    cancel_requested: Mapped[bool] = mapped_column(Boolean, default=False)
    lease_owner: Mapped[str | None] = mapped_column(String(128), default=None)
    lease_token: Mapped[str | None] = mapped_column(String(64), default=None)
    lease_expires_at: Mapped[datetime | None] = mapped_column(UTCDateTime, default=None)
    progress: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None)
    progress_seq: Mapped[int] = mapped_column(Integer, default=0)
    error: Mapped[dict[str, Any] | None] = mapped_column(JSON, default=None)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime, default=None)
    finished_at: Mapped[datetime | None] = mapped_column(UTCDateTime, default=None)

    motion_request: Mapped[MotionRequest] = relationship()
    # Id of the trajectory the job produced (the row that points at the job), read with
    # the job in one query; storing it too would duplicate ``trajectories.job_id``.
    trajectory_id: Mapped[int | None] = column_property(
        select(Trajectory.id)
        .where(Trajectory.job_id == id)
        .correlate_except(Trajectory)
        .scalar_subquery()
    )
