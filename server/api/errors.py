"""Mapping of :class:`server.errors.ServiceError` to HTTP answers."""

from __future__ import annotations

from http import HTTPStatus

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException

from server.errors import NotAuthenticated, ServiceError, TooManyAttempts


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


def install_error_handlers(app: FastAPI) -> None:
    """Answer every ``ServiceError`` and HTTP error with its status and an ``ErrorPublic``."""
    app.add_exception_handler(ServiceError, _service_error)
    app.add_exception_handler(HTTPException, _http_error)
    app.add_exception_handler(RequestValidationError, _validation_error)
