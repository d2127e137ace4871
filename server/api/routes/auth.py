"""Login, logout, the caller's account and password change."""

from __future__ import annotations

import secrets

from fastapi import APIRouter, Request, Response
from sqlalchemy import select

from server.api.cookies import clear_session_cookies, set_session_cookies
from server.api.deps import (
    CurrentUser,
    DatabaseDep,
    LoginDep,
    RecentLoginsDep,
    SettingsDep,
)
from server.api.one_hop import in_one_hop
from server.api.schemas.auth import LoginCreate, LoginPublic, PasswordChange
from server.api.schemas.common import ERROR_RESPONSES, ErrorPublic
from server.api.schemas.users import UserPublic
from server.audit import chain
from server.db.types import utc_now
from server.errors import Forbidden, NotAuthenticated
from server.models import AuthSession, User
from server.security import login_throttle
from server.security.login_guard import LoginGuard
from server.security.passwords import hash_password, verify_password
from server.security.tokens import new_token, token_digest

router = APIRouter(prefix="/auth", tags=["auth"], responses=ERROR_RESPONSES)


@router.post(
    "/login", responses={429: {"model": ErrorPublic, "description": "Too many failed logins"}}
)
@in_one_hop
def login(
    body: LoginCreate,
    request: Request,
    response: Response,
    db: DatabaseDep,
    settings: SettingsDep,
) -> LoginPublic:
    """Exchange credentials for a bearer token (and the console's cookie session).

    After ``login_max_failures`` failures for one name within ``login_window_s`` [s],
    further attempts answer 429 until the window has passed; so do logins beyond a client
    address's rate (``login_burst``, ``login_rate_per_s``) and, after
    ``password_check_wait_s``, beyond ``password_checks_max`` concurrent verifications.
    """
    guard: LoginGuard = request.app.state.login_guard
    guard.admit(request.client.host if request.client else "")
    with guard.password_slot():
        with db.transaction("write") as session:
            login_throttle.reserve_attempt(session, body.username, settings)
        with db.session("read") as session:
            user = session.scalars(select(User).where(User.username == body.username)).first()
        password_ok = verify_password(user.password_hash if user else None, body.password)
    if user is None or not password_ok or not user.active:
        with db.transaction("durable") as session:
            chain.append(session, "login.failed", actor=None, target=body.username[:128])
        raise NotAuthenticated("wrong user name or password")
    token, csrf = new_token(), secrets.token_hex(16)
    with db.transaction("durable") as session:
        login_throttle.clear_failures(session, user.username)
        session.add(AuthSession(user_id=user.id, token_sha256=token_digest(token), csrf_token=csrf))
        chain.append(session, "login", actor=user, target=f"user:{user.id}")
    set_session_cookies(request, response, settings, token, csrf)
    return LoginPublic(
        access_token=token,
        inactivity_timeout_s=settings.session_inactivity_timeout_s,
        password_change_required=user.must_change_password,
        user=UserPublic.model_validate(user),
    )


@router.post("/logout", status_code=204)
@in_one_hop
def logout(auth: LoginDep, response: Response, db: DatabaseDep, recent: RecentLoginsDep) -> None:
    """Revoke the caller's session (and forget it for the stop path)."""
    with db.transaction("durable") as session:
        session.get(AuthSession, auth.id).revoked_at = utc_now()
        chain.append(session, "logout", actor=auth.user, target=f"user:{auth.user.id}")
    recent.forget(auth.user.id, login_id=auth.id)
    clear_session_cookies(response)


@router.get("/me")
async def me(user: CurrentUser) -> UserPublic:
    """The caller's account."""
    return UserPublic.model_validate(user)


@router.post("/password", status_code=204)
@in_one_hop
def change_password(
    body: PasswordChange, auth: LoginDep, db: DatabaseDep, recent: RecentLoginsDep
) -> None:
    """Replace the caller's password; every other session of the caller is revoked."""
    with db.session("read") as session:  # the hash is read here only, never with the login
        password_hash = session.scalar(select(User.password_hash).where(User.id == auth.user.id))
    if not verify_password(password_hash, body.current_password):
        raise Forbidden("current password is wrong", field="current_password")
    with db.transaction("durable") as session:
        user = session.get(User, auth.user.id)
        user.password_hash = hash_password(body.new_password)
        user.must_change_password = False
        for other in session.scalars(
            select(AuthSession).where(
                AuthSession.user_id == user.id,
                AuthSession.id != auth.id,
                AuthSession.revoked_at.is_(None),
            )
        ):
            other.revoked_at = utc_now()
        chain.append(session, "password.change", actor=user, target=f"user:{user.id}")
    recent.forget(auth.user.id, keep=auth.id)
