"""Resolving the configured job runner and reading what it returns or raises.

The runner is pluggable (``Settings.job_runner``, default ``solver.jobs:run_motion``) but
its contract is the solver's one door, :mod:`solver.jobs`: it returns a ``MotionResult``
and raises ``JobCancelled`` when told to cancel. Its module may define ``warm_up()``, which
a worker calls once before it polls, and ``after_job()``, which it calls after each job's
outcome is stored (:func:`resolve_hook`).
"""

from __future__ import annotations

import hashlib
import importlib
import logging
import time
from collections.abc import Callable
from dataclasses import replace
from types import ModuleType
from typing import Any, Protocol

from server.errors import RunnerNotFound
from server.queue.json_safe import json_safe
from solver.jobs import JobCancelled, MotionResult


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
    ) -> MotionResult: ...


def _runner_module(import_path: str) -> ModuleType:
    """The module of ``module:function``; RunnerNotFound with the cause."""
    module_name = import_path.partition(":")[0]
    try:
        return importlib.import_module(module_name)
    except ImportError as error:
        raise RunnerNotFound(f"cannot import job runner module {module_name!r}: {error}") from error


def resolve_runner(import_path: str) -> JobRunner:
    """Import ``module:function``; raise :class:`RunnerNotFound` with the cause."""
    runner = getattr(_runner_module(import_path), import_path.partition(":")[2], None)
    if not callable(runner):
        raise RunnerNotFound(f"{import_path!r} is not a callable")
    return runner


def resolve_hook(import_path: str, name: str) -> Callable[[], None] | None:
    """The function ``name`` (no arguments: ``warm_up``, ``after_job``) of the module of
    ``module:function`` (a job runner's or a parameter checker's), or None if it has none."""
    hook = getattr(_runner_module(import_path), name, None)
    return hook if callable(hook) else None


def run_warm_up(warm_up: Callable[[], None], import_path: str, log: logging.Logger) -> None:
    """Call ``warm_up`` (``import_path``'s, for the log) and log how long it took; a failure
    is logged, not raised: what it would have built is built by the first use instead,
    which reports what fails."""
    start = time.perf_counter()
    try:
        warm_up()
    except Exception:
        log.exception("warm-up of %s failed", import_path)
        return
    log.info("warmed up %s in %.1f s", import_path, time.perf_counter() - start)


class MalformedResult(ValueError):
    """The runner returned something that is not a usable ``MotionResult``."""


def read_result(result: Any) -> MotionResult:
    """Check a runner's ``MotionResult`` (type, SHA-256, storable JSON) and return it cleaned."""
    if not isinstance(result, MotionResult):
        raise MalformedResult(f"runner returned {type(result).__name__}, not a MotionResult")
    data = bytes(result.trajectory_file)
    if result.content_hash != hashlib.sha256(data).hexdigest():
        raise MalformedResult("content_hash is not the SHA-256 of trajectory_file")
    try:
        series = {str(key): [float(v) for v in values] for key, values in result.series.items()}
        return replace(
            result,
            trajectory_file=data,
            summary=json_safe(result.summary),
            validation=json_safe(result.validation),
            series=series,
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
    """Whether ``error`` is the runner's answer to ``should_cancel`` (``JobCancelled``)."""
    return isinstance(error, JobCancelled)
