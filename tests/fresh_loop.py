"""Run a coroutine on an event loop of its own, in a thread of its own.

Playwright's sync API (the console tests' browser, a session-wide fixture) leaves an event
loop running in the worker's main thread for the rest of the run. ``asyncio.run`` and
``anyio.run`` refuse to start there ("Already running asyncio in this thread"), so a test
that pytest-xdist schedules after the console folder must not call them directly.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
from collections.abc import Coroutine
from typing import Any


def run_in_fresh_loop(coroutine: Coroutine[Any, Any, Any], timeout_s: float = 10.0) -> Any:
    """``asyncio.run(coroutine)`` in a new thread; its result, or what it raised."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, coroutine).result(timeout_s)
