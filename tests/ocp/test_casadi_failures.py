"""The casadi backend never returns a point that breaks a hard constraint."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from solved import problem, solved

from solver.errors import JobCancelled, SolverFailed
from solver.model import independent_joint_names, joint_range
from solver.ocp import casadi_backend
from solver.ocp.casadi_actuators import linearisation
from solver.ocp.casadi_violations import HARD_TOLERANCE, check_hard_constraints
from solver.ocp.casadi_warm_start import WARM_START_SHARE


def test_ipopt_stops_only_within_the_hard_tolerance() -> None:
    options = casadi_backend.IPOPT_OPTIONS
    assert options["constr_viol_tol"] <= HARD_TOLERANCE
    assert options["acceptable_constr_viol_tol"] <= HARD_TOLERANCE


def test_violation_beyond_the_tolerance_names_the_group() -> None:
    check_hard_constraints({"joint ranges": 0.0, "friction cone": 1e-9}, "Solve_Succeeded")
    with pytest.raises(SolverFailed, match=r"'friction cone' violated by 0.003"):
        check_hard_constraints(
            {"joint ranges": 1e-9, "friction cone": 3e-3}, "Maximum_Iterations_Exceeded"
        )


@pytest.mark.slow
def test_iteration_limit_far_from_feasible_is_a_solver_failure(monkeypatch) -> None:
    monkeypatch.setitem(casadi_backend.IPOPT_OPTIONS, "max_iter", 1)
    warm = dataclasses.replace(solved("sit"), v=solved("sit").v + 0.3)  # dynamics defects
    with pytest.raises(SolverFailed, match=r"Maximum_Iterations_Exceeded with '.+' violated"):
        casadi_backend.solve_casadi(problem("sit"), warm=warm)


@pytest.mark.slow
def test_warm_start_reports_progress_and_cancel_stops_before_the_transcription(monkeypatch) -> None:
    def no_transcription(*_, **__):
        pytest.fail("the transcription was built after a cancel request")

    monkeypatch.setattr(casadi_backend, "_Transcription", no_transcription)
    progress: list = []
    with pytest.raises(JobCancelled):
        casadi_backend.solve_casadi(
            problem("sit"), on_iteration=progress.append, should_cancel=lambda: bool(progress)
        )
    assert progress and progress[0].iteration == 1
    assert 0.0 < progress[0].fraction <= WARM_START_SHARE


def test_a_warm_start_the_hybrid_model_refuses_is_a_solver_failure_naming_the_joint() -> None:
    """fddp's 1.95 m / 110 kg stand once ended with right_ankle_yaw at -0.365 rad, outside
    Table II: the actuator rows cannot be linearised there, and the solve must end as a
    SolverFailed (a failed job, a bench row), not as the hybrid model's own error."""
    sit = problem("sit")
    q = sit.x0[: sit.exo.model.nq].copy()
    joint = independent_joint_names().index("right_ankle_yaw")
    q[7 + joint] = joint_range("right_ankle_yaw").lower - 0.2
    with pytest.raises(SolverFailed, match=r"casadi solver failed: .*right_ankle_yaw"):
        linearisation(sit.exo, q, q, np.zeros(20))


def test_a_joint_on_its_bound_as_ipopt_returns_it_is_linearised_at_the_bound() -> None:
    """IPOPT relaxes its bounds by 1e-8 relative: a previous round's solution with spine_x on
    its Table II bound came back 0.122 + a few 1e-9 and was refused (the 1.95 m / 110 kg casadi
    stand). Within RANGE_SLACK it is linearised at the bound, as the bound itself is;
    past it the refusal stands."""
    from solver.ocp.casadi_actuators import RANGE_SLACK

    sit = problem("sit")
    q = sit.x0[: sit.exo.model.nq].copy()
    joint = 7 + independent_joint_names().index("spine_x")
    upper = joint_range("spine_x").upper
    q[joint] = upper
    tau = solved("sit").tau[0]
    at_bound = linearisation(sit.exo, q, q, tau)
    q[joint] = upper + 0.5 * RANGE_SLACK
    past = linearisation(sit.exo, q, q, tau)
    # the same up to the resolution's own convergence (it warm-starts from its last call),
    # which the force derivative's central differences divide by their 2e-6 step
    assert np.allclose(past[:820], at_bound[:820], rtol=0, atol=1e-9)
    assert np.allclose(past[820:], at_bound[820:], rtol=0, atol=1e-3)
    q[joint] = upper + 1e-3
    with pytest.raises(SolverFailed, match=r"spine_x"):
        linearisation(sit.exo, q, q, tau)


def test_the_force_rows_first_order_term_matches_the_exact_map() -> None:
    """u(y + dy) = G_a(y + dy)^-T tau, the exact actuator forces, against the force rows'
    G_a(y)^-T tau + D dy: the error is second order in dy (a tenth of dy, a hundredth of the
    error), and without D it is first order (the rows the rounds did not settle with)."""
    from solver.hybrid import shared_kinematic_model

    sit = problem("sit")
    hybrid = shared_kinematic_model(sit.exo)
    q = solved("sit").q[len(solved("sit").q) // 2]
    tau = solved("sit").tau[len(solved("sit").tau) // 2]
    linear = linearisation(sit.exo, q, q, tau)
    force_map = linear[420:820].reshape(20, 20, order="F")
    derivative = linear[820:1220].reshape(20, 20, order="F")
    direction = np.random.default_rng(7).normal(size=20)
    direction /= np.linalg.norm(direction)
    errors, zeroth = [], []
    for size in (1e-2, 1e-3):
        moved = q[7:] + size * direction
        exact = np.linalg.solve(hybrid.actuator_map(moved)[1].T, tau)
        errors.append(np.abs(exact - force_map @ tau - derivative @ (size * direction)).max())
        zeroth.append(np.abs(exact - force_map @ tau).max())
    assert zeroth[1] > 20 * errors[1]  # D carries the first-order part
    assert errors[1] < 0.03 * errors[0]  # what is left is second order
