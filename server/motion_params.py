"""Synchronous check of motion parameters, so ``POST /motions`` answers 422 at once.

The checker is configured like the job runner (``Settings.params_checker``,
``module:function``) and must agree with it: the default is the solver's own
``solver.jobs.check_params``, the very parsing ``solver.jobs.run_motion`` starts with. A
checker raises the solver's ``InvalidParameters`` (``field``, ``reason``) for bad parameters.
"""

from __future__ import annotations

from typing import Any, Protocol

from server.queue.runner import resolve_runner
from solver.jobs import InvalidParameters


class ParamsChecker(Protocol):
    """``check(kind, params, wearer=...)``: returns for good parameters, raises for bad
    ones (``wearer``: the patient's {"height_m", "body_mass_kg"})."""

    def __call__(
        self, kind: str, params: dict[str, Any], *, wearer: dict[str, float] | None
    ) -> Any: ...


def resolve_params_checker(import_path: str) -> ParamsChecker:
    """Import ``module:function``; raise :class:`~server.errors.RunnerNotFound` if absent."""
    return resolve_runner(import_path)


def invalid_field(error: Exception) -> tuple[str, str] | None:
    """(field, reason) of a checker's bad-parameter error, None for any other error."""
    if isinstance(error, InvalidParameters):
        return error.field, error.reason
    return None
