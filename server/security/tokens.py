"""Random session tokens; only their SHA-256 is stored."""

from __future__ import annotations

import hashlib
import secrets


def new_token() -> str:
    """A fresh 256-bit token, URL-safe."""
    return secrets.token_urlsafe(32)


def token_digest(token: str) -> str:
    """The hex SHA-256 under which ``token`` is stored and looked up."""
    return hashlib.sha256(token.encode()).hexdigest()
