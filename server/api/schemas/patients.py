"""Patient bodies."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel, ConfigDict, Field

from server.api.schemas.common import ObjectId, StrictModel


class PatientCreate(StrictModel):
    """A new patient: pseudonymous code, height in [m], body mass in [kg]."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [{"code": "P-0042", "height_m": 1.74, "body_mass_kg": 71.5}]
        },
    )

    code: str = Field(pattern=r"^[A-Za-z0-9-]{3,32}$", description="Pseudonym; no names.")
    height_m: float = Field(ge=1.0, le=2.2, description="Standing height [m].")
    body_mass_kg: float = Field(ge=30.0, le=200.0, description="Body mass [kg].")


class PatientPublic(BaseModel):
    """A patient as their therapists see them."""

    model_config = ConfigDict(from_attributes=True)

    id: int
    code: str
    height_m: float
    body_mass_kg: float
    created_at: datetime
    therapist_ids: list[int]


class TherapistAssignment(StrictModel):
    """The complete set of therapists of a patient (admin only)."""

    user_ids: list[ObjectId] = Field(min_length=1, max_length=50)
