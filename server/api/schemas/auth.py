"""Login and password bodies."""

from __future__ import annotations

from pydantic import BaseModel, Field

from server.api.schemas.common import StrictModel
from server.api.schemas.users import UserPublic
from server.security.passwords import MIN_PASSWORD_LENGTH


class LoginCreate(StrictModel):
    """Credentials of a login."""

    username: str = Field(min_length=1, max_length=64, examples=["t.mueller"])
    password: str = Field(min_length=1, max_length=256, examples=["correct horse battery"])


class LoginPublic(BaseModel):
    """A successful login: send ``access_token`` as ``Authorization: Bearer``."""

    access_token: str
    token_type: str = "bearer"
    inactivity_timeout_s: float
    password_change_required: bool
    user: UserPublic


class PasswordChange(StrictModel):
    """Replace the caller's password (required after a one-time password)."""

    current_password: str = Field(min_length=1, max_length=256)
    new_password: str = Field(min_length=MIN_PASSWORD_LENGTH, max_length=256)
