"""Patients, known only by a pseudonymous code and the body data the solver needs."""

from __future__ import annotations

from datetime import datetime

from sqlalchemy import Column, Float, ForeignKey, Row, String, Table
from sqlalchemy.orm import Mapped, mapped_column, relationship

from server.db.base import Base
from server.db.types import UTCDateTime, utc_now
from server.models.user import User

patient_therapists = Table(
    "patient_therapists",
    Base.metadata,
    Column("patient_id", ForeignKey("patients.id", ondelete="CASCADE"), primary_key=True),
    Column("user_id", ForeignKey("users.id", ondelete="CASCADE"), primary_key=True),
)


class Patient(Base):
    """A wearer: height in [m], body mass in [kg], and the therapists assigned to them."""

    __tablename__ = "patients"

    id: Mapped[int] = mapped_column(primary_key=True)
    code: Mapped[str] = mapped_column(String(32), unique=True)
    height_m: Mapped[float] = mapped_column(Float)
    body_mass_kg: Mapped[float] = mapped_column(Float)
    created_by_id: Mapped[int | None] = mapped_column(ForeignKey("users.id", ondelete="SET NULL"))
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utc_now)

    therapists: Mapped[list[User]] = relationship(secondary=patient_therapists)

    @property
    def wearer(self) -> dict[str, float]:
        """The solver's ``wearer`` argument: height [m] and body mass [kg]."""
        return wearer_of(self)


def wearer_of(patient: Patient | Row) -> dict[str, float]:
    """The solver's ``wearer`` argument of a patient, or of a row of its ``height_m`` [m]
    and ``body_mass_kg`` [kg]."""
    return {"height_m": patient.height_m, "body_mass_kg": patient.body_mass_kg}
