"""One Box-FDDP run (a stage of :func:`solver.ocp.fddp_backend.solve_fddp`) and its
progress callback: the stop threshold, the feasible-guess test, the per-iteration report
and cancellation."""

from __future__ import annotations

import time
from collections.abc import Callable

import crocoddyl
import numpy as np
from numpy.typing import NDArray

from solver.errors import JobCancelled
from solver.ocp.progress import Progress

# Box-FDDP stops when the expected cost decrease falls below this; our costs are O(10-1000),
# so the last 1e-3 is below anything the validation can see and halves the iterations.
STOP_THRESHOLD = 1e-3
# A guess whose defects are all below this is its controls' rollout, and is given to
# Box-FDDP as feasible: otherwise a guess at a solution found at a high regularisation is
# never stepped from (the cost cannot fall), so FDDP never marks it feasible and stops with its
# regularisation at the maximum, not converged (the 1.95 m / 110 kg stand's, docs/ocp.md).
GAP_TOLERANCE = 1e-9


class ProgressCallback(crocoddyl.CallbackAbstract):
    """Reports each iteration; raises JobCancelled (through Crocoddyl) when asked to stop."""

    def __init__(
        self,
        on_iteration: Callable[[Progress], None] | None,
        should_cancel: Callable[[], bool] | None,
        max_iterations: int,
    ):
        super().__init__()
        self.on_iteration = on_iteration
        self.should_cancel = should_cancel
        self.max_iterations = max_iterations
        self.cancelled_at: int | None = None
        # Reports so far. Crocoddyl calls back once per iteration and once more on the one
        # at which it stops converged, which its ``iter`` does not count.
        self.calls = 0
        self.done = 0  # reports of the stages before this one
        self._base = 0.0  # the fraction reached when the current budget began
        self._budget_start = 0  # the report count at which it began
        self.fraction = 0.0  # the last fraction reported

    def rebase(self, max_iterations: int) -> None:
        """A new budget of ``max_iterations`` from the next report on (a fallback solve
        after a stage that used its own): the fraction goes on from the last one reported
        and fills what is left of 1 over the new budget, so it never falls and never
        passes 1; the iteration numbers count on."""
        self._base, self._budget_start = self.fraction, self.calls
        self.max_iterations = max_iterations

    def __call__(self, solver: crocoddyl.SolverAbstract) -> None:
        self.calls += 1
        iteration = self.done + int(solver.iter) + 1
        # the report on the stopping iteration of a full budget is one past it
        used = min((iteration - self._budget_start) / self.max_iterations, 1.0)
        self.fraction = max(self.fraction, self._base + (1.0 - self._base) * used)
        if self.on_iteration is not None:
            feasibility = max(float(solver.ffeas), float(solver.hfeas))
            self.on_iteration(Progress(iteration, float(solver.cost), feasibility, self.fraction))
        if self.should_cancel is not None and self.should_cancel():
            self.cancelled_at = iteration
            raise JobCancelled(iteration)


class FddpStage:
    """One Box-FDDP run of a solve: its start (``guess``), outcome and times [s];
    ``setup_time_s`` / ``setup_cpu_s``: what of them went to building the stage's problem and
    start (a coarse level's, a neighbour's transfer) rather than to Box-FDDP."""

    def __init__(
        self,
        solver: crocoddyl.SolverBoxFDDP,
        guess: str,
        converged: bool,
        solve_time_s: float,
        solve_cpu_s: float,
    ):
        self.solver = solver
        self.guess = guess
        self.converged = converged
        self.iterations = int(solver.iter)
        self.knots = int(solver.problem.T)
        self.solve_time_s = solve_time_s
        self.solve_cpu_s = solve_cpu_s
        self.setup_time_s = 0.0
        self.setup_cpu_s = 0.0

    def add_setup(self, wall_s: float, cpu_s: float) -> None:
        """Count the stage's setup [s] (wall, CPU) in its times, and as its setup."""
        self.solve_time_s += wall_s
        self.solve_cpu_s += cpu_s
        self.setup_time_s += wall_s
        self.setup_cpu_s += cpu_s

    def to_dict(self) -> dict[str, str | bool | int | float]:
        """JSON-ready summary (the trajectory's ``stats.extra["stages"]``)."""
        return {
            "guess": self.guess,
            "converged": self.converged,
            "iterations": self.iterations,
            "knots": self.knots,
            "solve_time_s": self.solve_time_s,
        }


def max_gap(shooting: crocoddyl.ShootingProblem, xs: list[NDArray], us: list[NDArray]) -> float:
    """Largest defect |f(x_k, u_k) (-) x_{k+1}| of a guess [m, rad, m/s, rad/s] (x_0 too)."""
    shooting.calc(xs, us)
    state = shooting.runningModels[0].state
    gaps = [state.diff(shooting.x0, xs[0])]
    for k, data in enumerate(shooting.runningDatas):
        gaps.append(state.diff(data.xnext, xs[k + 1]))
    return float(np.max(np.abs(gaps)))


def solve_stage(
    shooting: crocoddyl.ShootingProblem,
    callback: ProgressCallback,
    start: tuple[list[NDArray], list[NDArray]],
    max_iterations: int,
    guess: str,
    feasible: bool = False,
    init_reg: float | None = None,
    stop_threshold: float = STOP_THRESHOLD,
) -> FddpStage:
    """Box-FDDP from ``start`` for at most ``max_iterations``; JobCancelled if asked to.

    feasible: ``start`` is the rollout of its controls (Crocoddyl's ``is_feasible``);
    init_reg: Box-FDDP's initial regularisation (None: Crocoddyl's default, 1e-9);
    stop_threshold: the expected cost decrease it stops below (Crocoddyl's ``th_stop``).
    """
    solver = crocoddyl.SolverBoxFDDP(shooting)
    solver.th_stop = stop_threshold
    solver.setCallbacks([callback])
    xs, us = start
    begin, begin_cpu = time.perf_counter(), time.process_time()
    try:
        if init_reg is None:
            converged = solver.solve(xs, us, max_iterations, feasible)
        else:
            converged = solver.solve(xs, us, max_iterations, feasible, init_reg)
    except Exception as error:  # Crocoddyl wraps what the callback raised
        if callback.cancelled_at is not None:
            raise JobCancelled(callback.cancelled_at) from error
        raise
    elapsed, cpu = time.perf_counter() - begin, time.process_time() - begin_cpu
    return FddpStage(solver, guess, bool(converged), elapsed, cpu)
