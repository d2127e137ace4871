"""A job runner module with the worker's hooks, for its hook tests: ``warm_up`` records
each call and raises while ``FAIL`` is set; ``after_job`` records each call with its thread
and what ``SEEN`` (set by a test) reads then, and raises while ``FAIL_AFTER`` is set."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

from service_runner import run_motion  # noqa: F401  (the runner the settings name)

CALLS: list[str] = []
FAIL = False
AFTER: list[tuple[int, Any]] = []  # (thread ident, what SEEN returned) per after_job call
SEEN: Callable[[], Any] | None = None
FAIL_AFTER = False


def warm_up() -> None:
    CALLS.append("warm_up")
    if FAIL:
        raise RuntimeError("the model could not be built")


def after_job() -> None:
    AFTER.append((threading.get_ident(), SEEN() if SEEN is not None else None))
    if FAIL_AFTER:
        raise RuntimeError("the cache folder could not be written")
