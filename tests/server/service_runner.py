"""A job runner for queue tests: real, observable work without the solver.

It sleeps in ``params["steps"]`` steps of ``params["step_s"]`` [s], reports progress each
step, honours ``should_cancel`` and appends ``start``/``finish`` lines (tag, pid) to the
ledger file named by ``EXO_TEST_LEDGER`` with an fsync, so tests can count executions of
each job across processes, including ones killed with SIGKILL. It speaks the contract of the
solver's door, :mod:`solver.jobs` (its result type and errors).
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import threading
import time
from collections.abc import Callable
from typing import Any

from solver.jobs import InvalidParameters, JobCancelled, MotionResult


def _ledger(event: str, tag: str) -> None:
    path = os.environ.get("EXO_TEST_LEDGER")
    if not path:
        return
    with open(path, "a", encoding="utf-8") as ledger:
        ledger.write(f"{event} {tag} {os.getpid()}\n")
        ledger.flush()
        os.fsync(ledger.fileno())


def _lock_database_for(seconds: float) -> None:
    """Hold the SQLite file's write lock for ``seconds`` [s] from a thread, starting now, so
    the worker meets a locked database when it stores this result."""
    locked = threading.Event()

    def hold() -> None:
        path = os.path.join(os.environ["EXO_DATA_DIR"], "exo.sqlite")
        con = sqlite3.connect(path, isolation_level=None, timeout=5)
        try:
            con.execute("BEGIN IMMEDIATE")
            locked.set()
            time.sleep(seconds)
            con.execute("COMMIT")
        finally:
            con.close()

    threading.Thread(target=hold, daemon=True).start()
    locked.wait(5)


def check_params(
    kind: str, params: dict[str, Any], *, wearer: dict[str, float] | None = None
) -> None:
    """The synchronous check of ``POST /motions``: ``reject`` names a field to refuse."""
    if params.get("reject"):
        raise InvalidParameters(str(params["reject"]), f"rejected for {kind} by the test checker")


def run_motion(
    kind: str,
    params: dict[str, Any],
    *,
    wearer: dict[str, float] | None,
    on_progress: Callable[[dict[str, Any]], None],
    should_cancel: Callable[[], bool],
) -> MotionResult:
    """Work for ``steps * step_s`` [s] and return a small, deterministic trajectory."""
    tag = str(params.get("tag", "untagged"))
    steps = int(params.get("steps", 5))
    step_s = float(params.get("step_s", 0.02))
    if params.get("bad_field"):
        raise InvalidParameters(str(params["bad_field"]), "rejected by the test runner")
    _ledger("start", tag)
    for iteration in range(steps):
        if should_cancel():
            _ledger("cancelled", tag)
            raise JobCancelled(f"job {tag} cancelled at iteration {iteration}")
        time.sleep(step_s)
        on_progress(
            {
                "iteration": iteration + 1,
                "cost": 100.0 / (iteration + 1),
                "feasibility": 1e-3 / (iteration + 1),
                "fraction": (iteration + 1) / steps,
            }
        )
    body = json.dumps({"kind": kind, "params": params, "wearer": wearer}, sort_keys=True)
    data = f"EXOTRAJ 1\n{body}\n".encode()
    _ledger("finish", tag)
    if params.get("hold_lock_s"):
        _lock_database_for(float(params["hold_lock_s"]))
    passed = not params.get("fail_validation", False)
    return MotionResult(
        trajectory_file=data,
        content_hash=hashlib.sha256(data).hexdigest(),
        summary={
            "converged": True,
            "iterations": steps,
            "solve_time_s": steps * step_s,
            "cost": 100.0 / max(steps, 1),
            "backend": str(params.get("backend", "fddp")),
        },
        validation={
            "passed": passed,
            "checks": {"velocity": {"value": 1.0, "limit": 2.0, "passed": passed}},
        },
        series={"t": [0.0, 0.5, 1.0], "hip_right": [0.0, 0.2, 0.4]},
    )
