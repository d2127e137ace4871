"""One entry point for both backends: ``solve(problem, backend) -> Trajectory``."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from solver.errors import SolverFailed, UnknownBackend
from solver.ocp.assemble import assemble_trajectory
from solver.ocp.problem import Problem
from solver.ocp.progress import Progress
from solver.trajectory import Trajectory
from solver.trajectory.validation import validate

BACKENDS: tuple[str, ...] = ("fddp", "casadi")


def fddp_trajectory(
    problem: Problem,
    on_iteration: Callable[[Progress], None] | None = None,
    should_cancel: Callable[[], bool] | None = None,
) -> Trajectory:
    """The fddp solution as a Trajectory, not validated (the casadi warm start needs no
    validation); raises SolverFailed if it diverged, JobCancelled if asked to stop."""
    trajectory = _solve_fddp(problem, on_iteration, should_cancel, None)
    _check_finite(trajectory, "fddp")
    return trajectory


def _check_finite(trajectory: Trajectory, backend: str) -> None:
    arrays = (trajectory.q, trajectory.v, trajectory.tau, trajectory.contact_wrench)
    if not all(np.isfinite(array).all() for array in arrays):
        raise SolverFailed(
            backend,
            f"diverged after {trajectory.stats.iterations} iterations "
            "(non-finite states, torques or contact forces)",
        )


def _solve_fddp(
    problem: Problem,
    on_iteration: Callable[[Progress], None] | None,
    should_cancel: Callable[[], bool] | None,
    casadi_cache_dir: Path | None,
) -> Trajectory:
    from solver.ocp.fddp_backend import solve_fddp

    solution = solve_fddp(problem, on_iteration, should_cancel)
    return assemble_trajectory(
        problem,
        solution.xs,
        solution.us,
        solution.wrenches,
        backend="fddp",
        converged=solution.converged,
        iterations=solution.iterations,
        solve_time_s=solution.solve_time_s,
        cost=solution.cost,
        extra={"feasibility": solution.feasibility, "stop": solution.stop, "knots": problem.knots},
    )


def _solve_casadi(
    problem: Problem,
    on_iteration: Callable[[Progress], None] | None,
    should_cancel: Callable[[], bool] | None,
    casadi_cache_dir: Path | None,
) -> Trajectory:
    from solver.ocp.casadi_backend import solve_casadi

    return solve_casadi(problem, on_iteration, should_cancel, cache_dir=casadi_cache_dir)


def solve(
    problem: Problem,
    backend: str = "fddp",
    on_iteration: Callable[[Progress], None] | None = None,
    should_cancel: Callable[[], bool] | None = None,
    casadi_cache_dir: Path | None = None,
) -> Trajectory:
    """Solve a motion problem and return its validated trajectory.

    backend: "fddp" (Crocoddyl Box-FDDP, the paper's) or "casadi" (direct multiple shooting
    with hard constraints, IPOPT). on_iteration receives a Progress per solver iteration;
    should_cancel is polled each iteration and True raises JobCancelled; a diverged solve
    raises SolverFailed. casadi_cache_dir
    keeps the casadi backend's compiled-once stage derivatives between solves.
    """
    if backend not in BACKENDS:
        raise UnknownBackend(backend, BACKENDS)
    run = _solve_fddp if backend == "fddp" else _solve_casadi
    trajectory = run(problem, on_iteration, should_cancel, casadi_cache_dir)
    _check_finite(trajectory, backend)
    return trajectory.with_validation(validate(problem.exo, trajectory))
