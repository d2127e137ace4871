"""One entry point for both backends: ``solve(problem, backend) -> Trajectory``."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from solver.errors import UnknownBackend
from solver.ocp.assemble import check_finite
from solver.ocp.casadi_backend import solve_casadi
from solver.ocp.fddp_backend import fddp_trajectory
from solver.ocp.fddp_library import SolutionLibrary
from solver.ocp.problem import Problem
from solver.ocp.progress import Progress
from solver.ocp.validation import validate
from solver.trajectory import Trajectory

BACKENDS: tuple[str, ...] = ("fddp", "casadi")


def solve(
    problem: Problem,
    backend: str = "fddp",
    on_iteration: Callable[[Progress], None] | None = None,
    should_cancel: Callable[[], bool] | None = None,
    casadi_cache_dir: Path | None = None,
    fddp_library: SolutionLibrary | None = None,
) -> Trajectory:
    """Solve a motion problem and return its validated trajectory.

    backend: "fddp" (Crocoddyl Box-FDDP, the paper's) or "casadi" (direct multiple shooting
    with hard constraints, IPOPT). on_iteration receives a Progress per solver iteration;
    should_cancel is polled each iteration and True raises JobCancelled; a diverged solve
    raises SolverFailed. casadi_cache_dir keeps the casadi backend's compiled-once stage
    derivatives between solves. fddp_library: solved motions the fddp backend (and the
    casadi backend's fddp warm start) may start from (:mod:`solver.ocp.fddp_library`; the
    nearest compatible one, else the cold solve).
    """
    if backend not in BACKENDS:
        raise UnknownBackend(backend, BACKENDS)
    if backend == "fddp":
        trajectory = fddp_trajectory(problem, on_iteration, should_cancel, library=fddp_library)
    else:
        trajectory = solve_casadi(
            problem,
            on_iteration,
            should_cancel,
            cache_dir=casadi_cache_dir,
            fddp_library=fddp_library,
        )
        check_finite(trajectory, backend)
    return trajectory.with_validation(validate(problem.exo, trajectory))
