"""The console's cookie session: the token (HttpOnly) and its CSRF companion.

Both cookies live ``session_inactivity_timeout_s`` and are set again on every
cookie-carried request, so an active console stays logged in. They are ``Secure`` when
``Settings.cookie_secure`` says so or, when it is unset, unless the API was reached by a
loopback name (plain ``http://127.0.0.1`` during development).
"""

from __future__ import annotations

import ipaddress

from fastapi import Request, Response

from server.settings import Settings

SESSION_COOKIE = "exo_session"
CSRF_COOKIE = "exo_csrf"


def _is_loopback(host: str | None) -> bool:
    if not host or host == "localhost":
        return host == "localhost"
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def cookies_secure(request: Request, settings: Settings) -> bool:
    """Whether the session cookies get the ``Secure`` attribute for ``request``."""
    if settings.cookie_secure is not None:
        return settings.cookie_secure
    return request.url.scheme == "https" or not _is_loopback(request.url.hostname)


def set_session_cookies(
    request: Request, response: Response, settings: Settings, token: str, csrf: str
) -> None:
    """(Re)set both cookies with a full inactivity timeout as ``Max-Age`` [s]."""
    max_age = int(settings.session_inactivity_timeout_s)
    secure = cookies_secure(request, settings)
    response.set_cookie(
        SESSION_COOKIE, token, httponly=True, samesite="strict", max_age=max_age, secure=secure
    )
    response.set_cookie(CSRF_COOKIE, csrf, samesite="strict", max_age=max_age, secure=secure)


def clear_session_cookies(response: Response) -> None:
    """Remove both cookies (logout)."""
    response.delete_cookie(SESSION_COOKIE)
    response.delete_cookie(CSRF_COOKIE)
