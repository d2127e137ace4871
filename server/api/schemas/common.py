"""Shapes shared by every resource."""

from __future__ import annotations

from typing import Annotated

from fastapi import Path
from pydantic import BaseModel, ConfigDict, Field

# Ids are 64-bit on every backend; larger numbers are refused as input, not overflowed.
MAX_ID = 2**63 - 1
ObjectId = Annotated[int, Field(ge=1, le=MAX_ID)]
PathId = Annotated[int, Path(ge=1, le=MAX_ID)]


class StrictModel(BaseModel):
    """Base of request bodies: unknown fields are refused (no mass assignment)."""

    model_config = ConfigDict(extra="forbid")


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
    )
}
