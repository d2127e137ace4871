"""Mapping of :class:`server.errors.ServiceError` to HTTP answers."""

from __future__ import annotations

import logging
from http import HTTPStatus

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import OperationalError
from starlette.exceptions import HTTPException

from server.db.engine import gave_up_on_a_lock, is_deadlock, lost_the_database
from server.errors import (
    DatabaseBusy,
    DatabaseUnavailable,
    NotAuthenticated,
    ServiceError,
    TooManyAttempts,
)

logger = logging.getLogger(__name__)


async def _service_error(_request: Request, error: Exception) -> JSONResponse:
    assert isinstance(error, ServiceError)
    headers: dict[str, str] = {}
    if isinstance(error, NotAuthenticated):
        headers["WWW-Authenticate"] = "Bearer"
    if isinstance(error, TooManyAttempts):
        headers["Retry-After"] = str(int(error.retry_after_s + 0.999))
    return JSONResponse(
        {"detail": error.message, "code": error.code, "field": error.field},
        status_code=error.status_code,
        headers=headers,
    )


async def _http_error(_request: Request, error: Exception) -> JSONResponse:
    """Framework errors (unparsable body, unknown route, 413...) in the same shape."""
    assert isinstance(error, HTTPException)
    code = HTTPStatus(error.status_code).phrase.lower().replace(" ", "_").replace("-", "_")
    return JSONResponse(
        {"detail": str(error.detail), "code": code, "field": None},
        status_code=error.status_code,
        headers=error.headers,
    )


async def _validation_error(_request: Request, error: Exception) -> JSONResponse:
    """422 with each error's field and reason, never the input: it may be a password or a
    token, or a value JSON cannot carry (NaN)."""
    assert isinstance(error, RequestValidationError)
    detail = [
        {"loc": list(item["loc"]), "msg": item["msg"], "type": item["type"]}
        for item in error.errors()
    ]
    return JSONResponse({"detail": detail}, status_code=422)


# Retry-After [s] of each database refusal: a lock is usually free again within a second; a
# server restarting takes a few
BUSY_RETRY_AFTER_S = 1
UNAVAILABLE_RETRY_AFTER_S = 5


async def _database_error(request: Request, error: Exception) -> JSONResponse:
    """503 with ``Retry-After`` when the database gave up on a lock (``database_busy``: the
    transaction changed nothing) or is out of reach (``database_unavailable``); any other
    operational error stays a 500."""
    assert isinstance(error, OperationalError)
    refusal: ServiceError
    if gave_up_on_a_lock(error):
        refusal = DatabaseBusy("the database is busy: another transaction holds a lock; retry")
        retry_after_s = BUSY_RETRY_AFTER_S
    elif lost_the_database(error):
        refusal = DatabaseUnavailable(
            "the database does not answer; retry later (a change sent as the connection was"
            " lost may have been applied: read before sending it again)"
        )
        retry_after_s = UNAVAILABLE_RETRY_AFTER_S
    else:
        raise error
    # the driver's message, never the statement's parameters
    logger.log(
        logging.ERROR if is_deadlock(error) else logging.WARNING,
        "%s on %s %s: %s",
        refusal.code,
        request.method,
        request.url.path,
        error.orig,
    )
    answer = await _service_error(request, refusal)
    answer.headers["Retry-After"] = str(retry_after_s)
    return answer


def install_error_handlers(app: FastAPI) -> None:
    """Answer every ``ServiceError`` and HTTP error with its status and an ``ErrorPublic``,
    and a database that gave up on a lock or is out of reach with 503."""
    app.add_exception_handler(ServiceError, _service_error)
    app.add_exception_handler(OperationalError, _database_error)
    app.add_exception_handler(HTTPException, _http_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
