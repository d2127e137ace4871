"""The caller of a request: its login session and user, read in one Core statement.

Every authenticated request looks its login up by the token's digest. The lookup is a Core
select of the session's and the user's columns into two frozen values, :class:`Login` and
:class:`Caller`, rather than ORM objects: the ORM's loading of the same row (identity map,
instance state, the joined user) was about a tenth of a console poll's instructions. The
values are what the routes and the audit read of the caller (its id, name, role and
flags); a route that changes the user or the session reads it again in its own
transaction (``session.get(User, caller.id)``), as it did with the detached ORM objects.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime, timedelta

from sqlalchemy import Connection, Row, bindparam, select

from server.models import AuthSession, Role, User

_SESSIONS = AuthSession.__table__
_USERS = User.__table__
# Built once: building a select costs more than binding a value (about 0.1 ms a request on
# the project's 2-core host). The column order is the fields' order of Login and Caller.
_LOGIN = select(
    _SESSIONS.c.id,
    _SESSIONS.c.csrf_token,
    _SESSIONS.c.last_seen_at,
    _SESSIONS.c.revoked_at,
    _USERS.c.id,
    _USERS.c.username,
    _USERS.c.role,
    _USERS.c.active,
    _USERS.c.must_change_password,
    _USERS.c.created_at,
).select_from(_SESSIONS.join(_USERS, _SESSIONS.c.user_id == _USERS.c.id))
_LOGIN_BY_DIGEST = _LOGIN.where(_SESSIONS.c.token_sha256 == bindparam("digest"))
_LOGIN_BY_ID = _LOGIN.where(_SESSIONS.c.id == bindparam("login_id"))


@dataclass(frozen=True, slots=True)
class Caller:
    """The user of a request as its login lookup read it (never the password hash)."""

    id: int
    username: str
    role: Role
    active: bool
    must_change_password: bool
    created_at: datetime


@dataclass(frozen=True, slots=True)
class Login:
    """A login session as its lookup read it: times are UTC."""

    id: int
    csrf_token: str = field(repr=False)  # a secret: never in a log line or a traceback
    last_seen_at: datetime
    revoked_at: datetime | None
    user: Caller


def find_login(connection: Connection, digest: str) -> Login | None:
    """The login whose token has the SHA-256 hex ``digest`` (revoked or not), or None."""
    return _login(connection.execute(_LOGIN_BY_DIGEST, {"digest": digest}).first())


def live_caller(connection: Connection, login_id: int) -> Caller | None:
    """The user of login ``login_id`` as it is now, or None once the login ended (logout,
    revocation, the user deactivated; :func:`login_ended`): what a request that outlives its
    lookup (an event stream) reads again. Not its inactivity: the stream is its activity."""
    login = _login(connection.execute(_LOGIN_BY_ID, {"login_id": login_id}).first())
    return None if login is None or login_ended(login) else login.user


def _login(row: Row | None) -> Login | None:
    if row is None:
        return None
    return Login(row[0], row[1], row[2], row[3], Caller(*row[4:]))


ENDED = "session is unknown or revoked"
EXPIRED = "session expired after inactivity"


def login_refusal(login: Login | None, now: datetime, inactivity_timeout_s: float) -> str | None:
    """Why ``login`` cannot authenticate a request at ``now`` (UTC): :data:`ENDED` if it is
    unknown, revoked or its user deactivated, :data:`EXPIRED` if it was idle for longer than
    ``inactivity_timeout_s`` [s]; None if it is live."""
    if login_ended(login):
        return ENDED
    if now - login.last_seen_at > timedelta(seconds=inactivity_timeout_s):
        return EXPIRED
    return None


def login_ended(login: Login | None) -> bool:
    """Whether ``login`` is unknown, revoked or its user deactivated: ended for good,
    whatever its activity."""
    return login is None or login.revoked_at is not None or not login.user.active
