"""Motion requests: what a therapist asked the solver for, by whom and when."""

from __future__ import annotations

from datetime import datetime
from enum import StrEnum
from typing import Any

from sqlalchemy import JSON, Enum, ForeignKey
from sqlalchemy.orm import Mapped, mapped_column, relationship

from server.db.base import Base
from server.db.types import UTCDateTime, utc_now
from server.models.patient import Patient


class MotionType(StrEnum):
    """The motions the solver generates."""

    SIT = "sit"
    STAND = "stand"
    WALK = "walk"


class MotionRequest(Base):
    """One request; its job is the row of ``jobs`` with ``motion_request_id`` = ``id``."""

    __tablename__ = "motion_requests"

    id: Mapped[int] = mapped_column(primary_key=True)
    patient_id: Mapped[int] = mapped_column(
        ForeignKey("patients.id", ondelete="CASCADE"), index=True
    )
    type: Mapped[MotionType] = mapped_column(
        Enum(MotionType, name="motion_type", values_callable=lambda e: [m.value for m in e])
    )
    params: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    requested_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    requested_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)

    patient: Mapped[Patient] = relationship()
