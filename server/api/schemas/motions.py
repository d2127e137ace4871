"""Motion request bodies."""

from __future__ import annotations

from datetime import datetime
from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field, field_validator

from server.api.schemas.common import ObjectId, StrictModel
from server.models import JobState, MotionType

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
ParamValue = Annotated[str, Field(max_length=200)] | FiniteFloat | int | bool
# Safety limits and approval state are never request parameters (OWASP API3).
FORBIDDEN_PARAMS = frozenset({"approved", "limits", "joint_limits", "validation"})


class MotionCreate(StrictModel):
    """Ask for a motion; the solver checks ``params`` in detail and fails the job if bad."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [{"patient_id": 1, "type": "stand", "params": {"backend": "fddp"}}]
        },
    )

    patient_id: ObjectId
    type: MotionType
    params: dict[Annotated[str, Field(max_length=64)], ParamValue] = Field(
        default_factory=dict, max_length=32
    )

    @field_validator("params")
    @classmethod
    def _check_params(cls, params: dict[str, Any]) -> dict[str, Any]:
        forbidden = sorted(FORBIDDEN_PARAMS & params.keys())
        if forbidden:
            raise ValueError(f"{forbidden[0]!r} is not a request parameter")
        backend = params.get("backend")
        if backend is not None and backend not in ("fddp", "casadi"):
            raise ValueError(f"backend must be 'fddp' or 'casadi', got {backend!r}")
        return params


class MotionPublic(BaseModel):
    """A motion request and the id of its job."""

    id: int
    patient_id: int
    type: MotionType
    params: dict[str, Any]
    requested_by: int | None
    requested_at: datetime
    job_id: int
    job_state: JobState
