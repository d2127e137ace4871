"""Each default motion solved once per test session, shared by the ocp and trajectory tests."""

from __future__ import annotations

from functools import cache, lru_cache

from solver.model import ExoModel, build_model
from solver.ocp import build_problem, parse_params, solve
from solver.ocp.problem import Problem
from solver.trajectory import Trajectory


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
    return solve(problem(kind), backend)
