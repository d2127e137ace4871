"""The failed-login throttle: an attempt is reserved before the password is verified.

Reserving (count the name's failures in the window, refuse when at the limit, else insert
a failure row) is one write transaction, serialised per name (``BEGIN IMMEDIATE`` on
SQLite, a transaction-scoped advisory lock on PostgreSQL). Concurrent guesses therefore
see each other's reservations, so at most ``login_max_failures`` passwords of one name are
ever verified per window. A successful login deletes the name's failures, its own
reservation included.
"""

from __future__ import annotations

from datetime import timedelta

from sqlalchemy import delete, func, select, text
from sqlalchemy.orm import Session

from server.db.types import utc_now
from server.errors import TooManyAttempts
from server.models import LoginFailure
from server.settings import Settings

# Namespace of the per-name advisory locks (any constant; audit appends use another).
_PG_LOGIN_LOCK_SPACE = 0x4C4F47


def reserve_attempt(session: Session, username: str, settings: Settings) -> None:
    """Count ``username``'s recent failures and record this attempt as one, in ``session``.

    Raises :class:`TooManyAttempts` when ``login_max_failures`` failures happened within
    ``login_window_s`` [s]. Call in a write transaction and commit before verifying.
    """
    if session.get_bind().dialect.name == "postgresql":
        session.execute(
            text("SELECT pg_advisory_xact_lock(:space, hashtext(:name))"),
            {"space": _PG_LOGIN_LOCK_SPACE, "name": username},
        )
    window_start = utc_now() - timedelta(seconds=settings.login_window_s)
    failures = session.scalar(
        select(func.count()).where(
            LoginFailure.username == username, LoginFailure.at > window_start
        )
    )
    if failures >= settings.login_max_failures:
        raise TooManyAttempts(settings.login_window_s)
    session.add(LoginFailure(username=username))


def clear_failures(session: Session, username: str) -> None:
    """Forget ``username``'s failures (and the reservation) after a successful login."""
    session.execute(delete(LoginFailure).where(LoginFailure.username == username))
