"""Mapping of :class:`server.errors.ServiceError` to HTTP answers."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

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


def install_error_handlers(app: FastAPI) -> None:
    """Answer every ``ServiceError`` with its status and an ``ErrorPublic`` body."""
    app.add_exception_handler(ServiceError, _service_error)
