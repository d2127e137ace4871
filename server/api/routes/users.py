"""Accounts, managed by admins only."""

from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from server import accounts
from server.api.deps import Admin, DatabaseDep, ReadSession, RecentLoginsDep
from server.api.one_hop import in_one_hop
from server.api.schemas.common import ERROR_RESPONSES, PathId
from server.api.schemas.users import UserCreate, UserPublic, UserUpdate
from server.audit import chain
from server.errors import Conflict, NotFound
from server.models import Role, User

router = APIRouter(prefix="/users", tags=["users"], responses=ERROR_RESPONSES)


@router.get("")
def list_users(_admin: Admin, session: ReadSession) -> list[UserPublic]:
    """Every account."""
    return [UserPublic.model_validate(u) for u in session.scalars(select(User).order_by(User.id))]


@router.post("", status_code=201)
@in_one_hop
def create_user(body: UserCreate, admin: Admin, db: DatabaseDep) -> UserPublic:
    """Create an account (audited)."""
    try:
        with db.transaction("durable") as session:
            user = accounts.create_user(
                session, body.username, body.password, body.role, actor=admin
            )
    except IntegrityError as error:
        raise Conflict(f"user name {body.username!r} is taken", field="username") from error
    return UserPublic.model_validate(user)


@router.patch("/{user_id}")
@in_one_hop
def update_user(
    user_id: PathId, body: UserUpdate, admin: Admin, db: DatabaseDep, recent: RecentLoginsDep
) -> UserPublic:
    """Change a role or (de)activate an account; deactivation revokes its sessions (audited)."""
    with db.transaction("durable") as session:
        user = session.get(User, user_id)
        if user is None:
            raise NotFound("user", user_id)
        changes = body.model_dump(exclude_none=True, mode="json")
        loses_admin = body.active is False or body.role not in (None, Role.ADMIN)
        if user.role == Role.ADMIN and user.active and loses_admin and _active_admins(session) == 1:
            raise Conflict("the last active admin cannot be deactivated or demoted")
        if body.role is not None:
            user.role = body.role
        if body.active is not None:
            user.active = body.active
            if not body.active:
                accounts.revoke_sessions(session, user_id)
        chain.append(session, "user.update", actor=admin, target=f"user:{user_id}", details=changes)
    if body.active is False:
        recent.forget(user_id)  # its revoked sessions, for the stop path too
    return UserPublic.model_validate(user)


def _active_admins(session: Session) -> int:
    return session.scalar(
        select(func.count()).where(User.role == Role.ADMIN, User.active.is_(True))
    )


@router.post("/{user_id}/revoke-sessions", status_code=204)
@in_one_hop
def revoke_user_sessions(
    user_id: PathId, admin: Admin, db: DatabaseDep, recent: RecentLoginsDep
) -> None:
    """End every live session of an account (audited), for the stop path too."""
    with db.transaction("durable") as session:
        if session.get(User, user_id) is None:
            raise NotFound("user", user_id)
        accounts.revoke_sessions(session, user_id)
        chain.append(session, "user.revoke_sessions", actor=admin, target=f"user:{user_id}")
    recent.forget(user_id)
