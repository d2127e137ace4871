"""Box-FDDP solves of the default motions: convergence, validation, the issue's targets."""

from __future__ import annotations

import ast
import subprocess
import sys

import numpy as np
import pytest
from solved import exo, problem, solved
from threadpoolctl import threadpool_info, threadpool_limits

from solver.errors import JobCancelled, UnknownBackend
from solver.model import posture
from solver.ocp import solve
from solver.ocp.fddp_backend import solve_fddp
from solver.ocp.paper_cost import paper_cost, regularisation_cost

pytestmark = pytest.mark.slow


def checks(kind: str) -> dict:
    return (
        solved(kind)["validation"]
        if isinstance(solved(kind), dict)
        else solved(kind).validation["checks"]
    )


@pytest.mark.parametrize("kind", ["sit", "stand", "walk"])
def test_default_motion_converges_and_passes_validation(kind: str) -> None:
    trajectory = solved(kind)
    assert trajectory.stats.converged
    failed = {n: c for n, c in trajectory.validation["checks"].items() if not c["passed"]}
    assert not failed, failed


def test_sit_lowers_the_com_by_the_drop_within_1_cm() -> None:
    trajectory = solved("sit")
    drop = exo().com_m(trajectory.q[0])[2] - exo().com_m(trajectory.q[-1])[2]
    assert abs(drop - 0.06) < 0.01
    assert checks("sit")["com_drop_error_m"]["value"] == pytest.approx(abs(drop - 0.06))


def test_stand_returns_to_standing() -> None:
    trajectory = solved("stand")
    standing = posture(exo(), "standing")
    np.testing.assert_allclose(exo().com_m(trajectory.q[-1]), exo().com_m(standing), atol=0.01)
    assert checks("stand")["posture_final_error"]["passed"]


def test_walk_advances_each_foot_by_two_steps_and_reports_the_com_margin() -> None:
    trajectory = solved("walk")
    for name in trajectory.sole_frames:
        start, end = (exo().frame_placement(trajectory.q[i], name).translation for i in (0, -1))
        np.testing.assert_allclose(end - start, [0.2, 0.0, 0.0], atol=0.01)
    margin = checks("walk")["min_com_support_margin_m"]
    assert margin["limit"] == 0.0 and np.isfinite(margin["value"])


def test_paper_cost_plus_regularisation_matches_the_solver_cost_without_barriers() -> None:
    t = solved("sit")
    recomputed = paper_cost(problem("sit"), t.q, t.v, t.tau)
    assert recomputed == pytest.approx(t.stats.paper_cost, rel=1e-12)
    extra = regularisation_cost(problem("sit"), t.q, t.a, t.contact_wrench, t.in_contact)
    assert extra > 0.0 and t.stats.paper_cost + extra <= t.stats.cost + 1e-9
    # the barriers are inactive at the solution: Crocoddyl's cost is eq. (6) plus the two terms
    assert t.stats.paper_cost + extra == pytest.approx(t.stats.cost, rel=1e-3)


def test_progress_is_reported_and_cancel_stops_the_solve() -> None:
    seen: list[int] = []
    with pytest.raises(JobCancelled) as caught:
        solve(
            problem("stand"),
            "fddp",
            on_iteration=lambda p: seen.append(p.iteration),
            should_cancel=lambda: len(seen) >= 1,
        )
    assert seen == [1] and caught.value.iteration == 1


def _openmp_threads() -> set[int]:
    return {pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "openmp"}


def test_the_solve_holds_openmp_to_its_thread_count_and_restores_it() -> None:
    """Eigen parallelises Crocoddyl's large products over OpenMP's thread count, not over
    ``shooting.nthreads``: the solve holds the runtime (the one Crocoddyl loaded) to one."""
    seen: list[set[int]] = []
    with threadpool_limits(limits=2, user_api="openmp"):
        assert _openmp_threads() == {2}
        solution = solve_fddp(problem("sit"), on_iteration=lambda p: seen.append(_openmp_threads()))
        assert _openmp_threads() == {2}
    assert seen and all(threads == {1} for threads in seen)
    # one thread: the CPU time the solve reports is at most its wall time (plus clock grain)
    assert 0.0 < solution.solve_cpu_s <= solution.solve_time_s + 0.01


def test_unknown_backend() -> None:
    with pytest.raises(UnknownBackend, match="known backends: fddp, casadi"):
        solve(problem("sit"), "ipopt")


_KNOT_THREADS = """
import crocoddyl  # noqa: F401
from solver.model import build_model
from solver.ocp import build_problem, parse_params
from solver.ocp.fddp_backend import set_knot_threads
from solver.ocp.fddp_models import HarnessActuation, build_shooting_problem

exo = build_model()
counts = []
for support in (0.0, 0.3, 0.0):  # default, supported, default again
    problem = build_problem(exo, parse_params("sit", {"body_weight_support": support}))
    shooting, _ = build_shooting_problem(problem)
    python_model = isinstance(shooting.runningModels[0].differential.actuation, HarnessActuation)
    assert python_model == (support > 0.0)
    before = shooting.nthreads
    set_knot_threads(shooting, 1)
    counts.append((before, shooting.nthreads))
print("COUNTS", counts)
"""


def test_knot_threads_are_set_without_crocoddyl_s_warning() -> None:
    """Once a Python model (the harness's actuation) has made its data, Crocoddyl runs
    every problem of the process on one thread and warns on stderr at any setting: one
    thread is set silently in every order, and still set where Crocoddyl would run more.
    In a fresh process, since that state is process-wide."""
    run = subprocess.run(
        [sys.executable, "-c", _KNOT_THREADS], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr
    counts = ast.literal_eval(run.stdout.split("COUNTS", 1)[1].strip())
    (default_before, default_after), supported, (later_before, later_after) = counts
    assert default_before > 1 and default_after == 1  # held to one where it would run more
    assert supported == (1, 1) and (later_before, later_after) == (1, 1)
    assert "Warning" not in run.stderr, run.stderr
