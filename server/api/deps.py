"""FastAPI dependencies: settings, database, the authenticated user and role checks."""

from __future__ import annotations

import functools
import hmac
import logging
import re
import threading
from collections.abc import AsyncIterator, Awaitable, Callable
from datetime import datetime, timedelta
from typing import Annotated

from fastapi import Depends, Request, Response
from fastapi.concurrency import run_in_threadpool
from fastapi.dependencies.models import Dependant
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.exc import DBAPIError, OperationalError
from sqlalchemy.exc import TimeoutError as PoolTimeout
from sqlalchemy.orm import Session

from server.api.cookies import SESSION_COOKIE, set_session_cookies
from server.api.login import Caller, Login, find_login, login_refusal
from server.api.one_hop import DEFERRED_RENEWAL, after_the_route, runs_in_one_hop
from server.api.stop_logins import STOP_FRESH_S, RecentLogins
from server.db.engine import gave_up_on_a_lock, lost_the_database
from server.db.sessions import Database
from server.db.types import utc_now
from server.errors import Forbidden, NotAuthenticated
from server.models import AuthSession, Role
from server.security.tokens import token_digest
from server.settings import Settings

API_PREFIX = "/api/v1"
CSRF_HEADER = "X-CSRF-Token"
_SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
# Paths a user whose password must change may still use.
_PASSWORD_CHANGE_PATHS = frozenset(
    f"{API_PREFIX}/auth/{name}" for name in ("password", "logout", "me")
)

# A stop is never refused to a logged-in user: neither a missing CSRF token (a forged request
# can only stop the robot into a held posture) nor a pending password change blocks it.
_STOP_PATH = re.compile(rf"^{API_PREFIX}/sessions/[0-9]+/(stop|estop)\Z")
# The robot's other commands: a due login renewal runs after the command has reached the
# supervisor and gives up quietly when the database refuses it, since behind another
# process's write lock it would hold the command up to the busy timeout (10 s); a stop
# renews nothing (the next request does).
_COMMAND_PATH = re.compile(
    rf"^{API_PREFIX}/(sessions/\d+/(preflight|arm|start|heartbeat)|supervisor/(acknowledge|release))$"
)
logger = logging.getLogger(__name__)

_bearer = HTTPBearer(auto_error=False, description="The `access_token` of a login.")


# Dependencies that do no I/O are async: FastAPI runs sync ones in the thread pool, one
# hop each (two for a generator), which costs more than they do. The same rule for routes:
# a route whose work is a few indexed reads (the console polls them: health, a job, the
# patients, the caller) is async and reads on the event loop, since a read never waits on
# SQLite's write lock (WAL) and a hop costs more than the reads (two per sync route: the
# route and its response validation). Writes, file bodies and anything that can wait run
# in the pool, where waiting blocks no other request, least of all a stop: the writes as
# ``@in_one_hop`` routes (server/api/one_hop.py), one hop per request.
async def get_settings(request: Request) -> Settings:
    """The settings the app was created with."""
    return request.app.state.settings


async def get_database(request: Request) -> Database:
    """The app's database."""
    return request.app.state.database


SettingsDep = Annotated[Settings, Depends(get_settings)]
DatabaseDep = Annotated[Database, Depends(get_database)]
# The login's and the read session's own dependencies, run by every authenticated request,
# read the two from the app's state themselves: FastAPI solves each dependency node at every
# request (a cached one too), and these three nodes were 7 % of a GET's instructions
# (callgrind, api_load's GET mix in process: 3.60 -> 3.34 M; the OpenAPI document unchanged).


async def get_read_session(request: Request) -> AsyncIterator[Session]:
    """A session for reads (deferred transaction), closed after the request.

    Async, so that FastAPI opens and closes it on the event loop rather than in two
    thread-pool hops: opening does no I/O (the connection is taken at the route's first
    query, in the route's thread), closing ends the read transaction (a ROLLBACK, which
    never waits on a lock) and returns the connection to the pool.
    """
    session = request.app.state.database.session("read")
    try:
        yield session
    finally:
        session.close()
        # A login renewal that get_auth_session deferred to a route's hop is still here if
        # the route never ran (a role check or the body refused the request): the request's
        # reads are over, so it holds no read session during its write. Here rather than in
        # get_auth_session, which is then no generator (each costs FastAPI a context manager
        # and a cancel scope a request): FastAPI closes this session after every dependency
        # that took it, the login's among them.
        if (left := request.scope.pop(DEFERRED_RENEWAL, None)) is not None:
            await run_in_threadpool(left)


ReadSession = Annotated[Session, Depends(get_read_session)]


async def get_auth_session(
    request: Request,
    response: Response,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)],
    read: ReadSession,
) -> Login:
    """The caller's live login session, from the bearer token or the console's cookie.

    Cookie-carried sessions must echo the CSRF token in ``X-CSRF-Token`` on unsafe methods
    (compared in constant time) and get their cookies' ``Max-Age`` renewed. Activity older
    than a twentieth of the inactivity timeout is refreshed, except by a stop (the fastest
    path: it waits on no database write; the next request renews).

    The lookup is one indexed Core read of the session and its user into frozen values
    (:mod:`server.api.login`), run on the event loop: a read never waits on SQLite's write
    lock (WAL), and a thread-pool hop costs more than the query. It runs in the request's
    read session (``ReadSession``, the same object for the whole request), so a route that
    reads there reads in the same transaction, one BEGIN for both; for any other route that
    session is closed right after the lookup, so a write's hop or a stream holds no
    connection or WAL snapshot from it. The rare renewal is a write, so it runs in the
    thread pool, where waiting on the lock blocks no other request:
    in the route's own hop when the route is an ``@in_one_hop`` one, else in a hop of its
    own (also when a later check refuses the request before such a route ran: then when
    the read session closes, :func:`get_read_session`).
    """
    db: Database = request.app.state.database
    settings: Settings = request.app.state.settings
    token = credentials.credentials if credentials else request.cookies.get(SESSION_COOKIE)
    if not token:
        raise NotAuthenticated("log in first: send 'Authorization: Bearer <access_token>'")
    digest = token_digest(token)
    recent: RecentLogins = request.app.state.recent_logins
    # the path the router matched (the URL's may differ: it drops tabs and newlines)
    stopping = request.method == "POST" and _STOP_PATH.match(request.scope["path"]) is not None
    try:
        auth = None
        if stopping:  # from memory first: fresh, or while the database is known to be away
            window_s = settings.session_inactivity_timeout_s if recent.database_lost else None
            auth = _stop_login(recent, digest, window_s or STOP_FRESH_S)
        if auth is None:
            auth = _looked_up(read, digest, recent, stopping, settings)
    finally:
        if not _route_reads(request):
            read.close()
    now = utc_now()
    if (refusal := login_refusal(auth, now, settings.session_inactivity_timeout_s)) is not None:
        raise NotAuthenticated(refusal)
    assert auth is not None  # login_refusal refuses a missing login
    sent_csrf = request.headers.get(CSRF_HEADER, "").encode()
    if (
        credentials is None
        and not stopping
        and request.method not in _SAFE_METHODS
        and not hmac.compare_digest(sent_csrf, auth.csrf_token.encode())
    ):
        raise Forbidden(f"cookie sessions must send the {CSRF_HEADER} header")
    if (
        auth.user.must_change_password
        and request.url.path not in _PASSWORD_CHANGE_PATHS
        and not stopping
    ):
        raise Forbidden("change the one-time password first: POST /api/v1/auth/password")
    renew_after = timedelta(seconds=settings.session_inactivity_timeout_s / 20)
    if now - auth.last_seen_at > renew_after and not stopping:  # a stop waits on no write
        renewal = functools.partial(_renew, db, auth.id, now)
        if _COMMAND_PATH.match(request.url.path) is not None:
            renewal = after_the_route(functools.partial(_renew_quietly, renewal, auth.id))
        if runs_in_one_hop(request):
            request.scope[DEFERRED_RENEWAL] = renewal
        else:
            await run_in_threadpool(renewal)
    if credentials is None:
        set_session_cookies(request, response, settings, token, auth.csrf_token)
    return auth


def _looked_up(
    read: Session, digest: str, recent: RecentLogins, stopping: bool, settings: Settings
) -> Login | None:
    """The login of ``digest`` as the database has it (then remembered for the stop path);
    for a stop whose database cannot answer (out of reach or busy), the login as this
    process last confirmed it within the inactivity timeout, if it did (logged)."""
    try:
        auth = find_login(read.connection(), digest)
    except (DBAPIError, PoolTimeout) as error:
        lost = _lost(error)
        if lost:
            recent.database_lost = True
        if not stopping or not (lost or _busy(error)):
            raise
        auth = _stop_login(recent, digest, settings.session_inactivity_timeout_s)
        if auth is None:
            raise
        logger.warning(
            "a stop on login %d without the database, which cannot answer (%s): its login "
            "as confirmed before",
            auth.id,
            getattr(error, "orig", error),
        )
        return auth
    recent.database_lost = False
    if auth is not None:
        recent.remember(digest, auth)
    return auth


def _lost(error: Exception) -> bool:
    """Whether a login lookup's ``error`` is the database out of reach: a lost or refused
    connection (``lost_the_database``), one the driver found broken, or no pooled connection
    free within the pool's timeout."""
    if isinstance(error, PoolTimeout):
        return True
    if isinstance(error, OperationalError):
        return lost_the_database(error)
    return isinstance(error, DBAPIError) and error.connection_invalidated


def _busy(error: Exception) -> bool:
    return isinstance(error, OperationalError) and gave_up_on_a_lock(error)


async def get_recent_logins(request: Request) -> RecentLogins:
    """The app's memory of confirmed logins (server.api.stop_logins)."""
    return request.app.state.recent_logins


RecentLoginsDep = Annotated[RecentLogins, Depends(get_recent_logins)]


def _stop_login(recent: RecentLogins, digest: str, age_s: float) -> Login | None:
    """The login of ``digest`` if the database confirmed it within ``age_s`` [s]."""
    confirmed = recent.confirmed_within(digest, age_s)
    return None if confirmed is None else confirmed[0]


# Attribute of an APIRoute: whether it (or a dependency other than the login's) takes the
# ReadSession, decided at its first request (on the route itself: ids of the routes of a
# discarded app could be reused by another app's).
_READS = "exo_reads_in_request_session"


def _route_reads(request: Request) -> bool:
    """Whether the route serving ``request`` reads in the request's ``ReadSession`` beyond
    the login lookup of :func:`get_auth_session` (decided once per route)."""
    route = request.scope.get("route")
    dependant = getattr(route, "dependant", None)
    if dependant is None:
        return False
    reads = getattr(route, _READS, None)
    if reads is None:
        reads = _takes_read_session(dependant)
        setattr(route, _READS, reads)
    return reads


def _takes_read_session(dependant: Dependant) -> bool:
    return any(
        sub.call is get_read_session
        or (sub.call is not get_auth_session and _takes_read_session(sub))
        for sub in dependant.dependencies
    )


# Logins whose renewal is under way: another renewal of one of them is skipped, so that a
# console's heartbeats (4 a second) behind a held write lock take no pool thread each
_RENEWING: set[int] = set()
_RENEWING_LOCK = threading.Lock()


def _renew(db: Database, auth_id: int, now: datetime) -> None:
    """Record activity on a login session (a write transaction), unless a renewal of it is
    under way already."""
    with _RENEWING_LOCK:
        if auth_id in _RENEWING:
            return
        _RENEWING.add(auth_id)
    try:
        with db.transaction("write") as session:
            session.get(AuthSession, auth_id).last_seen_at = now
    finally:
        with _RENEWING_LOCK:
            _RENEWING.discard(auth_id)


def _renew_quietly(renew: Callable[[], None], auth_id: int) -> None:
    """``renew`` after a robot command: its failure is logged, never the command's answer
    (the command has reached the supervisor; the next request renews)."""
    try:
        renew()
    except Exception:
        logger.warning("login %d: the renewal after a robot command failed", auth_id, exc_info=True)


LoginDep = Annotated[Login, Depends(get_auth_session)]


async def get_current_user(auth: LoginDep) -> Caller:
    """The authenticated user."""
    return auth.user


CurrentUser = Annotated[Caller, Depends(get_current_user)]


def require_role(*roles: Role) -> Callable[[Login], Awaitable[Caller]]:
    """A dependency admitting only users with one of ``roles`` (403 otherwise)."""
    allowed = ", ".join(role.value for role in roles)

    async def check(auth: LoginDep) -> Caller:  # not through CurrentUser: a node less
        if auth.user.role not in roles:
            raise Forbidden(f"needs role {allowed}; you are {auth.user.role.value}")
        return auth.user

    return check


Therapist = Annotated[Caller, Depends(require_role(Role.THERAPIST))]
Admin = Annotated[Caller, Depends(require_role(Role.ADMIN))]
TherapistOrEngineer = Annotated[Caller, Depends(require_role(Role.THERAPIST, Role.ENGINEER))]
