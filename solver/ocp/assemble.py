"""Assemble the backend-independent Trajectory from a backend's states, controls, wrenches."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.errors import SolverFailed
from solver.ocp.paper_cost import paper_cost
from solver.ocp.problem import Problem
from solver.ocp.schedule import BOTH_FEET
from solver.trajectory import SolverStats, Trajectory


def assemble_trajectory(
    problem: Problem,
    xs: NDArray,
    us: NDArray,
    wrenches: Sequence[dict[str, NDArray]],
    *,
    backend: str,
    converged: bool,
    iterations: int,
    solve_time_s: float,
    cost: float,
    extra: dict[str, Any],
) -> Trajectory:
    """Trajectory of a solution: xs (N+1, nq+nv), us (N, 20), per-interval sole wrenches.

    Accelerations follow the semi-implicit Euler scheme both backends use:
    a_k = (v_{k+1} - v_k) / dt.
    """
    nq = problem.exo.model.nq
    q, v = xs[:, :nq].copy(), xs[:, nq:].copy()
    dt = problem.time_step_s
    stage_phases = problem.phase_of_knot()
    contact_wrench = np.zeros((problem.knots, len(BOTH_FEET), 6))
    in_contact = np.zeros((problem.knots, len(BOTH_FEET)), dtype=bool)
    for k, phase in enumerate(stage_phases):
        for i, name in enumerate(BOTH_FEET):
            if name in phase.spec.contacts:
                in_contact[k, i] = True
                contact_wrench[k, i] = wrenches[k][name]
    stats = SolverStats(
        backend=backend,
        converged=converged,
        iterations=iterations,
        solve_time_s=float(solve_time_s),
        cost=float(cost),
        paper_cost=paper_cost(problem, q, v, us),
        extra=extra,
    )
    return Trajectory(
        kind=problem.kind,
        time_s=problem.time_grid_s(),
        q=q,
        v=v,
        a=np.diff(v, axis=0) / dt,
        tau=np.array(us, dtype=float),
        contact_wrench=contact_wrench,
        in_contact=in_contact,
        phases=tuple(phase.spec.label for phase in stage_phases),
        sole_frames=BOTH_FEET,
        joint_names=problem.exo.joint_names,
        params=problem.params.to_dict(),
        targets=problem.targets(),
        model_identity=problem.exo.identity,
        stats=stats,
    )


def check_finite(trajectory: Trajectory, backend: str) -> None:
    """Raise SolverFailed(backend) if states, torques or contact forces are not all finite."""
    arrays = (trajectory.q, trajectory.v, trajectory.tau, trajectory.contact_wrench)
    if not all(np.isfinite(array).all() for array in arrays):
        raise SolverFailed(
            backend,
            f"diverged after {trajectory.stats.iterations} iterations "
            "(non-finite states, torques or contact forces)",
        )
