"""Synchronous check of motion parameters, so ``POST /motions`` answers 422 at once.

The checker is configured like the job runner (``Settings.params_checker``,
``module:function``) and must agree with it: the default runs the solver's own parsers
(``solver.jobs.split_backend`` and ``solver.ocp.parse_params``), which the default runner
applies again before solving. A checker raises an exception carrying ``field`` and
``reason`` (the solver's ``InvalidParameters``) for bad parameters.
"""

from __future__ import annotations

from typing import Any, Protocol

from server.queue.runner import resolve_runner


class ParamsChecker(Protocol):
    """``check(kind, params)``: returns for good parameters, raises for bad ones."""

    def __call__(self, kind: str, params: dict[str, Any]) -> None: ...


def check_with_solver(kind: str, params: dict[str, Any]) -> None:
    """Parse ``params`` of motion ``kind`` as the solver will; raise its InvalidParameters."""
    from solver.jobs import split_backend  # imported on use: the server does not need solver
    from solver.ocp import parse_params

    _, motion_params = split_backend(params)
    parse_params(kind, motion_params)


def resolve_params_checker(import_path: str) -> ParamsChecker:
    """Import ``module:function``; raise :class:`~server.errors.RunnerNotFound` if absent."""
    return resolve_runner(import_path)


def invalid_field(error: Exception) -> tuple[str, str] | None:
    """(field, reason) of a checker's bad-parameter error, None for any other error."""
    field, reason = getattr(error, "field", None), getattr(error, "reason", None)
    if isinstance(field, str) and isinstance(reason, str):
        return field, reason
    return None
