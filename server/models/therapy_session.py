"""Therapy sessions (an approved trajectory scheduled for a patient) and their logs.

The hardware supervisor writes ``session_logs`` in batches: each row holds ``n_samples``
reference and measured samples of the joints named in ``channels``, packed by
:mod:`server.storage.samples`.
"""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Any

from sqlalchemy import JSON, Enum, Float, ForeignKey, Integer, LargeBinary, String, UniqueConstraint
from sqlalchemy.orm import Mapped, mapped_column

from server.db.base import Base
from server.db.types import UTCDateTime, utc_now


class SessionState(StrEnum):
    """Life of a therapy session, advanced by the supervisor."""

    SCHEDULED = "scheduled"
    RUNNING = "running"
    COMPLETED = "completed"
    ABORTED = "aborted"


class TherapySession(Base):
    """A scheduled run of one approved trajectory (pinned to the approval's hash)."""

    __tablename__ = "sessions"

    id: Mapped[int] = mapped_column(primary_key=True)
    patient_id: Mapped[int] = mapped_column(
        ForeignKey("patients.id", ondelete="CASCADE"), index=True
    )
    trajectory_id: Mapped[int] = mapped_column(ForeignKey("trajectories.id", ondelete="CASCADE"))
    approval_id: Mapped[int] = mapped_column(ForeignKey("approvals.id", ondelete="CASCADE"))
    state: Mapped[SessionState] = mapped_column(
        Enum(SessionState, name="session_state", values_callable=lambda e: [m.value for m in e]),
        default=SessionState.SCHEDULED,
    )
    scheduled_for: Mapped[datetime | None] = mapped_column(UTCDateTime, default=None)
    notes: Mapped[str] = mapped_column(String(500), default="")
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)
    started_at: Mapped[datetime | None] = mapped_column(UTCDateTime, default=None)
    ended_at: Mapped[datetime | None] = mapped_column(UTCDateTime, default=None)
    end_reason: Mapped[str | None] = mapped_column(String(200), default=None)


class SessionLog(Base):
    """One batch of reference vs measured samples; ``t_start_s`` and ``period_s`` in [s]."""

    __tablename__ = "session_logs"
    __table_args__ = (UniqueConstraint("session_id", "batch_seq"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    session_id: Mapped[int] = mapped_column(ForeignKey("sessions.id", ondelete="CASCADE"))
    batch_seq: Mapped[int] = mapped_column(Integer)
    t_start_s: Mapped[float] = mapped_column(Float)
    period_s: Mapped[float] = mapped_column(Float)
    n_samples: Mapped[int] = mapped_column(Integer)
    channels: Mapped[list[Any]] = mapped_column(JSON)
    reference: Mapped[bytes] = mapped_column(LargeBinary)
    measured: Mapped[bytes] = mapped_column(LargeBinary)
