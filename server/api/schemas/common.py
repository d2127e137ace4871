"""Shapes shared by every resource."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any

from fastapi import Path
from pydantic import AfterValidator, AwareDatetime, BaseModel, ConfigDict, Field, field_validator

# Ids are 64-bit on every backend; larger numbers are refused as input, not overflowed.
MAX_ID = 2**63 - 1
ObjectId = Annotated[int, Field(ge=1, le=MAX_ID)]
PathId = Annotated[int, Path(ge=1, le=MAX_ID)]


# Timestamps a request may carry: timezone-aware (offset or Z) and within these years, so
# converting to UTC can never overflow and every backend stores them.
MIN_YEAR, MAX_YEAR = 2000, 2199


def _bounded_utc(value: datetime) -> datetime:
    if not MIN_YEAR <= value.year <= MAX_YEAR:
        raise ValueError(f"must lie in the years {MIN_YEAR}..{MAX_YEAR}")
    return value.astimezone(UTC)


RequestDatetime = Annotated[AwareDatetime, AfterValidator(_bounded_utc)]


def _contains_nul(value: Any) -> bool:
    if isinstance(value, str):
        return "\x00" in value
    if isinstance(value, dict):
        return any(_contains_nul(k) or _contains_nul(v) for k, v in value.items())
    if isinstance(value, list | tuple | set | frozenset):
        return any(_contains_nul(item) for item in value)
    return False


class StrictModel(BaseModel):
    """Base of request bodies: unknown fields are refused (no mass assignment), floats must
    be finite and strings free of NUL characters (which PostgreSQL cannot store)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)

    @field_validator("*", mode="after")
    @classmethod
    def _refuse_nul(cls, value: Any) -> Any:
        if _contains_nul(value):
            raise ValueError("NUL characters are not allowed")
        return value


class ErrorPublic(BaseModel):
    """Every error the service raises on purpose: a reason, a code and the field at fault."""

    detail: str
    code: str
    field: str | None = None


ERROR_RESPONSES: dict[int | str, dict[str, object]] = {
    status: {"model": ErrorPublic, "description": description}
    for status, description in (
        (400, "The body could not be parsed (not JSON, not UTF-8)"),
        (401, "Not logged in, or the session expired or was revoked"),
        (403, "The caller's role may not do this"),
        (404, "Unknown id, or an object of a patient not assigned to the caller"),
        (409, "The object's state does not allow this"),
        (413, "Request body larger than the payload limit"),
        (
            503,
            "The database was busy (a lock held too long) or out of reach (both with"
            " Retry-After), or the supervisor did not answer",
        ),
    )
}
