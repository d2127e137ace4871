"""User bodies."""

from __future__ import annotations

from datetime import datetime

from pydantic import BaseModel, ConfigDict, Field

from server.api.schemas.common import StrictModel
from server.models import Role
from server.security.passwords import MIN_PASSWORD_LENGTH

USERNAME_PATTERN = r"^[A-Za-z0-9_.-]{3,64}$"


class UserCreate(StrictModel):
    """A new account (admin only)."""

    model_config = ConfigDict(
        extra="forbid",
        json_schema_extra={
            "examples": [
                {"username": "t.mueller", "password": "a long passphrase", "role": "therapist"}
            ]
        },
    )

    username: str = Field(pattern=USERNAME_PATTERN)
    password: str = Field(min_length=MIN_PASSWORD_LENGTH, max_length=256)
    role: Role


class UserUpdate(StrictModel):
    """Change of role or activation (admin only); deactivation ends every session."""

    role: Role | None = None
    active: bool | None = None


class UserPublic(BaseModel):
    """An account as others see it (never the password hash)."""

    model_config = ConfigDict(from_attributes=True)

    id: int
    username: str
    role: Role
    active: bool
    created_at: datetime
