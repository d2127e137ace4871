"""Each default motion solved once per test run, shared by every test that needs one.

In one process the solves are cached in memory. When the suite runs in several worker
processes (``bash test.sh`` runs two, pytest-xdist), the first worker to ask for a motion
solves it under a file lock in the run's shared folder (``EXO_TEST_SHARED_DIR``, made by
``tests/conftest.py``) and writes it in the trajectory file format; the others wait on the lock
and read it back, which gives the same trajectory, validation included (the format's round
trip is tested in tests/trajectory/test_file_format.py).
"""

from __future__ import annotations

import fcntl
import os
from functools import cache, lru_cache
from pathlib import Path

from solver.model import ExoModel, build_model
from solver.ocp import build_problem, parse_params, solve
from solver.ocp.problem import Problem
from solver.trajectory import Trajectory, load, save

SHARED_DIR_VARIABLE = "EXO_TEST_SHARED_DIR"


@lru_cache(maxsize=1)
def exo() -> ExoModel:
    """The default model (no wearer)."""
    return build_model()


@cache
def problem(kind: str) -> Problem:
    """The default problem of a motion."""
    return build_problem(exo(), parse_params(kind, {}))


def solved(kind: str, backend: str = "fddp") -> Trajectory:
    """The default motion solved by a backend (validated); ``solved("walk")`` and
    ``solved("walk", "fddp")`` share one solve."""
    return _solved(kind, backend)


@cache
def _solved(kind: str, backend: str) -> Trajectory:
    shared = os.environ.get(SHARED_DIR_VARIABLE)
    if not shared:
        return solve(problem(kind), backend)
    path = Path(shared) / f"{kind}-{backend}.traj"
    with open(path.with_suffix(".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if path.exists():
            return load(path)
        trajectory = solve(problem(kind), backend)
        partial = path.with_suffix(".partial")
        save(trajectory, partial)
        os.replace(partial, path)
        return trajectory
