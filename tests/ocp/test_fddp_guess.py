"""The Box-FDDP starting point: quasi-static torques with the harness, and the warm start."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from solved import exo, problem, solved

from solver.model.harness import Harness
from solver.ocp.fddp_backend import build_shooting_problem, solve_fddp
from solver.ocp.fddp_guess import (
    checked_guess,
    initial_guess,
    quasi_static_controls,
    reference_start,
)
from solver.ocp.problem import Problem


def _supported(kind: str, support: float) -> Problem:
    return replace(problem(kind), params=replace(problem(kind).params, body_weight_support=support))


def _statics_residual(p: Problem, x: np.ndarray, u: np.ndarray, contacts) -> float:
    """|g(q) - tau_h(q) - S u| left after the best contact wrenches [N, Nm]: zero when u
    holds the posture with some wrenches of the knot's soles (Pinocchio's RNEA at rest)."""
    model, data = p.exo.model, p.exo.model.createData()
    q = x[: model.nq]
    zero = np.zeros(model.nv)
    gravity = pin.rnea(model, data, q, zero, zero).copy()
    harness = Harness.of(p.exo, float(p.params.body_weight_support)).generalized_force(p.exo, q)
    rest = gravity - harness
    rest[6:] -= u
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    jt = np.hstack(
        [
            pin.getFrameJacobian(model, data, p.exo.frame_id(name), pin.LOCAL_WORLD_ALIGNED).T
            for name in sorted(contacts)
        ]
    )
    wrenches = np.linalg.lstsq(jt, rest, rcond=None)[0]
    return float(np.max(np.abs(jt @ wrenches - rest)))


def test_without_support_the_torques_are_crocoddyls_quasi_static_ones() -> None:
    p = problem("stand")
    shooting, problem_stages = build_shooting_problem(p)
    xs = initial_guess(p)
    ours = quasi_static_controls(p, shooting, problem_stages, xs)
    theirs = shooting.quasiStatic(xs[:-1])
    assert all(np.array_equal(a, b) for a, b in zip(ours, theirs, strict=True))


def test_with_support_the_torques_hold_each_posture_with_the_harness() -> None:
    p = _supported("stand", 0.4)
    shooting, problem_stages = build_shooting_problem(p)
    xs = initial_guess(p)
    ours = quasi_static_controls(p, shooting, problem_stages, xs)
    plain = shooting.quasiStatic(xs[:-1])
    for k in (0, len(ours) // 2, len(ours) - 1):
        contacts = problem_stages[k].contacts
        assert _statics_residual(p, xs[k], ours[k], contacts) < 1e-8
        # Crocoddyl's own answer leaves the harness's force unbalanced (45 N and more here)
        assert _statics_residual(p, xs[k], plain[k], contacts) > 10.0


def test_a_guess_that_does_not_fit_the_knots_is_refused() -> None:
    p = problem("sit")
    shooting, problem_stages = build_shooting_problem(p)
    xs, us = reference_start(p, shooting, problem_stages, harness_statics=False)
    with pytest.raises(ValueError, match=r"guess has 50 states and 50 controls; this sit has 50"):
        checked_guess(p, (xs[:-1], us))
    with pytest.raises(ValueError, match=r"controls \(20,\)"):
        checked_guess(p, (xs, [u[:-1] for u in us]))
    with pytest.raises(ValueError, match="non-finite"):
        checked_guess(p, (xs, [u * np.nan for u in us]))
    with pytest.raises(ValueError, match="guess has 50 states"):
        solve_fddp(p, guess=(xs[:-1], us))


@pytest.mark.slow
def test_a_warm_start_at_the_solution_converges_at_once() -> None:
    """The default sit solved, then solved again from its own (xs, us): <= 2 iterations to
    the same cost (the warm-start path issue 15 will use from the nearest solved motion)."""
    trajectory = solved("sit")
    xs = np.hstack([trajectory.q, trajectory.v])
    solution = solve_fddp(problem("sit"), guess=(list(xs), list(trajectory.tau)))
    assert solution.converged and solution.iterations <= 2
    assert solution.cost == pytest.approx(trajectory.stats.cost, rel=1e-3)
    assert exo().model.nq + exo().model.nv == xs.shape[1]


def test_a_guess_with_gaps_is_solved_as_the_reference_guess_is() -> None:
    """The reference guess given as a warm start (its gaps are not zero: not a rollout)
    solves exactly as the default start does."""
    p = problem("sit")
    shooting, problem_stages = build_shooting_problem(p)
    start = reference_start(p, shooting, problem_stages, harness_statics=False)
    given, default = solve_fddp(p, guess=start), solve_fddp(p)
    assert given.iterations == default.iterations and given.cost == default.cost
    assert np.array_equal(given.xs, default.xs) and given.stages[0].guess == "guess"
