"""Creating accounts and ending their sessions; shared by the API and ``exo user add``."""

from __future__ import annotations

from sqlalchemy import update
from sqlalchemy.orm import Session

from server.audit import chain
from server.db.types import utc_now
from server.models import AuthSession, Role, User
from server.security.passwords import hash_password


def create_user(
    session: Session,
    username: str,
    password: str,
    role: Role,
    *,
    actor: chain.Actor | None,
    must_change_password: bool = False,
) -> User:
    """Add an account with an Argon2id-hashed password and audit it (no secret logged)."""
    user = User(
        username=username,
        password_hash=hash_password(password),
        role=role,
        must_change_password=must_change_password,
    )
    session.add(user)
    session.flush()
    chain.append(
        session,
        "user.create",
        actor=actor,
        target=f"user:{user.id}",
        details={"username": username, "role": role.value},
    )
    return user


def revoke_sessions(session: Session, user_id: int) -> None:
    """Revoke every live login session of user ``user_id``."""
    session.execute(
        update(AuthSession)
        .where(AuthSession.user_id == user_id, AuthSession.revoked_at.is_(None))
        .values(revoked_at=utc_now())
    )
