"""Resolving the configured job runner and reading what it returns or raises.

The solver's ``MotionResult`` is read by attribute (a mapping works too), and its errors
by their documented attributes, so the worker needs no import of ``solver``.
"""

from __future__ import annotations

import hashlib
import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from server.errors import RunnerNotFound
from server.queue.json_safe import json_safe


class JobRunner(Protocol):
    """``solver.jobs.run_motion``'s signature."""

    def __call__(
        self,
        kind: str,
        params: dict[str, Any],
        *,
        wearer: dict[str, float] | None,
        on_progress: Callable[[dict[str, Any]], None],
        should_cancel: Callable[[], bool],
    ) -> Any: ...


def resolve_runner(import_path: str) -> JobRunner:
    """Import ``module:function``; raise :class:`RunnerNotFound` with the cause."""
    module_name, _, attribute = import_path.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as error:
        raise RunnerNotFound(f"cannot import job runner module {module_name!r}: {error}") from error
    runner = getattr(module, attribute, None)
    if not callable(runner):
        raise RunnerNotFound(f"{import_path!r} is not a callable")
    return runner


@dataclass(frozen=True)
class RunOutput:
    """The parts of a ``MotionResult`` the service stores."""

    trajectory_file: bytes
    content_hash: str
    summary: dict[str, Any]
    validation: dict[str, Any]
    series: dict[str, list[float]]

    @property
    def validation_passed(self) -> bool:
        """The solver's own verdict on its trajectory (limits, start pose, ...)."""
        return bool(self.validation.get("passed", False))


class MalformedResult(ValueError):
    """The runner returned something that is not a usable ``MotionResult``."""


def read_result(result: Any) -> RunOutput:
    """Read a ``MotionResult`` and check that ``content_hash`` is the file's SHA-256."""

    def part(name: str) -> Any:
        value = result.get(name) if isinstance(result, Mapping) else getattr(result, name, None)
        if value is None:
            raise MalformedResult(f"result has no {name!r}")
        return value

    data = bytes(part("trajectory_file"))
    digest = hashlib.sha256(data).hexdigest()
    if part("content_hash") != digest:
        raise MalformedResult("content_hash is not the SHA-256 of trajectory_file")
    try:
        series = {str(key): [float(v) for v in values] for key, values in part("series").items()}
        return RunOutput(
            data, digest, json_safe(part("summary")), json_safe(part("validation")), series
        )
    except (TypeError, ValueError, AttributeError) as error:
        raise MalformedResult(f"result is not storable: {error}") from error


def describe_error(error: Exception) -> dict[str, Any]:
    """The job's ``error`` for a runner exception: type, message and the solver's details."""
    described: dict[str, Any] = {"type": type(error).__name__, "message": str(error)}
    for attribute in ("field", "reason", "limit", "detail"):
        value = getattr(error, attribute, None)
        if value is not None:
            described[attribute] = value if isinstance(value, int | float | bool) else str(value)
    return described


def is_cancellation(error: Exception) -> bool:
    """Whether ``error`` is the runner's ``JobCancelled`` (by name: no solver import)."""
    return type(error).__name__ == "JobCancelled"
