"""The Box-FDDP starting points: the reference-posture guess or a caller's warm start.

The reference-posture guess is states at rest moving through the phase-end reference
postures and the quasi-static torques that hold them: the joint torques u of the statics
``S u + J_c(q)^T f + tau_h(q) = g(q)`` (S the joint selection, J_c the stacked 6D contact
Jacobians of the knot's stage, f their wrenches, tau_h the harness's generalised force,
g the generalised gravity), the least-norm (u, f), clipped to the torque limits.

Crocoddyl's ``ShootingProblem.quasiStatic`` solves that system without tau_h: it takes the
generalised force of the actuation model at u = 0 (our ``HarnessActuation``'s tau_h) as
zero. With a 1.95 m / 110 kg wearer's stand it asks 1.24 x the 57 Nm spine-pitch limit at
the sitting start whatever the support; clipped, the guess leaves velocity gaps of 1.40, and
before the drives' armature (docs/model.md) Box-FDDP stalled there (since, it converges in
8 iterations: docs/wearer.md, "The heavy stand"). ``harness_statics=True``
(:func:`quasi_static_controls`) adds the harness's share. The first solve keeps Crocoddyl's
torques, which every grid row but that stand solved from (with the harness's statics the
1.95 m / 110 kg sit converges to a lower-cost plan with the spine pitch at 100 % of its
limit, which the replay cannot track: docs/wearer.md, "The heavy stand");
:func:`solver.ocp.fddp_backend.solve_fddp` restarts from the guess with the harness when
that solve does not converge. The coarse first level of a walk with support starts from the
harness's statics (its solution is only a guess for the finer levels, and from Crocoddyl's
torques it stalls: docs/ocp.md, "Walks with body-weight support").
"""

from __future__ import annotations

from collections.abc import Sequence

import crocoddyl
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.model.harness import Harness, HarnessForce
from solver.ocp.problem import Problem
from solver.ocp.stages import Stage

# A warm start: N + 1 states (nq + nv each) and N controls (the 20 joint torques [N, Nm]).
Guess = tuple[Sequence[NDArray[np.float64]], Sequence[NDArray[np.float64]]]


def initial_guess(problem: Problem) -> list[NDArray[np.float64]]:
    """States at rest moving through the phase-end reference postures (N + 1 states).

    Within a phase, q goes from the previous phase's reference posture to this one's on the
    configuration manifold; the reference postures keep the CoM over the stance sole, so the
    quasi-static torques of the guess are within the limits.
    """
    model = problem.exo.model
    zero_v = np.zeros(model.nv)
    start = problem.x0[: model.nq]
    xs = [problem.x0.copy()]
    for phase in problem.phases:
        for j in range(1, phase.spec.knots + 1):
            q = pin.interpolate(model, start, phase.posture_target, j / phase.spec.knots)
            xs.append(np.concatenate([q, zero_v]))
        start = phase.posture_target
    return xs


def quasi_static_controls(
    problem: Problem,
    shooting: crocoddyl.ShootingProblem,
    problem_stages: tuple[Stage, ...],
    xs: Sequence[NDArray[np.float64]],
) -> list[NDArray[np.float64]]:
    """Quasi-static joint torques [N, Nm] of the N first states, with the harness's force.

    Crocoddyl's least-norm solution of ``[S J_c^T] [u; f] = g(q)``, minus the same least-norm
    map applied to tau_h(q): by linearity that is the solution of the statics with the
    harness, ``= g(q) - tau_h(q)``. Without support it is Crocoddyl's answer unchanged.
    """
    controls = [np.array(u) for u in shooting.quasiStatic(list(xs[:-1]))]
    support = float(problem.params.body_weight_support)
    if support == 0.0:
        return controls
    exo = problem.exo
    harness = HarnessForce(exo, Harness.of(exo, support))
    data = exo.model.createData()
    nu = exo.model.nv - 6
    selection = np.vstack([np.zeros((6, nu)), np.eye(nu)])
    for u, x, stage in zip(controls, xs[:-1], problem_stages, strict=True):
        q = x[: exo.model.nq]
        tau_h = harness.force(q)
        pin.computeJointJacobians(exo.model, data, q)
        pin.updateFramePlacements(exo.model, data)
        jacobians = [
            pin.getFrameJacobian(exo.model, data, exo.frame_id(name), pin.LOCAL_WORLD_ALIGNED)
            for name in sorted(stage.contacts)
        ]
        statics = np.hstack([selection, *(jacobian.T for jacobian in jacobians)])
        u -= (np.linalg.pinv(statics) @ tau_h)[:nu]
    return controls


def reference_start(
    problem: Problem,
    shooting: crocoddyl.ShootingProblem,
    problem_stages: tuple[Stage, ...],
    harness_statics: bool,
) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """The reference-posture guess (xs, us), its quasi-static torques clipped to the limits:
    Crocoddyl's (``harness_statics`` False) or with the harness's force in the statics."""
    xs = initial_guess(problem)
    if harness_statics:
        us = quasi_static_controls(problem, shooting, problem_stages, xs)
    else:
        us = [np.array(u) for u in shooting.quasiStatic(xs[:-1])]
    effort = problem.exo.model.effortLimit[6:]
    return xs, [np.clip(u, -effort, effort) for u in us]


def checked_guess(
    problem: Problem, guess: Guess
) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]:
    """A caller's guess as lists of float arrays; ValueError naming what does not fit."""
    model = problem.exo.model
    xs = [np.asarray(x, dtype=np.float64) for x in guess[0]]
    us = [np.asarray(u, dtype=np.float64) for u in guess[1]]
    n, nx, nu = problem.knots, model.nq + model.nv, model.nv - 6
    if len(xs) != n + 1 or len(us) != n:
        raise ValueError(
            f"guess has {len(xs)} states and {len(us)} controls; "
            f"this {problem.kind} has {n} knots: {n + 1} states and {n} controls expected"
        )
    if any(x.shape != (nx,) for x in xs) or any(u.shape != (nu,) for u in us):
        raise ValueError(f"guess states must have shape ({nx},) and controls ({nu},)")
    if not all(np.all(np.isfinite(a)) for a in (*xs, *us)):
        raise ValueError("guess has non-finite values")
    return xs, us
