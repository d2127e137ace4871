"""Actuator forces along a single-phase motion's own reference: how fast it may be.

Sit and stand track one minimum-jerk blend from the start posture q0 to the phase-end
posture q1 (:mod:`solver.ocp.stages`: ``q_ref(t) = q0 (+) p(t / T) dq`` with
``dq = q1 (-) q0`` and ``p`` :func:`solver.ocp.profiles.smooth_step`). Along it the velocity
is ``p'(t/T) dq / T`` and the acceleration ``p''(t/T) dq / T^2`` (a constant twist of the
floating base and the joints, so both exact), and inverse dynamics splits at each instant
into a static part and one that scales with 1/T^2:

    tau(t) = g(q) - tau_h(q) - J^T lambda_static  +  (M(q) qdd + C(q, qd) qd - J^T dlambda)

with the static part that of :mod:`solver.feasibility.static_load` at each instant, and
``dlambda`` the soles' extra wrench the acceleration asks, split as the static balance is
(:func:`~solver.feasibility.static_load.balancing_wrenches`: the base rows of eq. (2)
vanish, a load goes to shifting force between the soles before it goes to their moments,
the ankles, as in the stand's forward lean). Mapped to the 20 actuators by
``u = G_a^-T tau_y``, every sample is u = a + b s + c (T_ref / T)^2 in the support fraction
s and the duration T: :func:`reference_actuator_forces` returns a, b, c.

The walk is not analysed this way: its phase-to-phase blends move the pelvis between the
soles faster than a CoP inside the support could (the reference asks 1.4-2.7 x Table I at
the default 0.72 s support phases, docs/wearer.md), and its plan follows the contacts and
the load transfer, not the blend.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.errors import Infeasible
from solver.feasibility.static_load import (
    balancing_wrenches,
    sole_jacobians,
    static_joint_torques,
)
from solver.hybrid import (
    ActuatorOutOfRange,
    HybridModelError,
    OutOfRange,
    shared_kinematic_model,
)
from solver.model import ExoModel
from solver.ocp.problem import Problem
from solver.ocp.profiles import smooth_step

SAMPLES = 41  # instants along the blend, both ends included


@dataclass(frozen=True)
class ReferenceLoad:
    """Actuator forces along the reference: u(t_i) = a_i + b_i s + c_i (T_ref / T)^2.

    times_s: (SAMPLES,) instants at the reference's own duration duration_s (= T_ref) [s];
    unsupported, slope, dynamic: (SAMPLES, 20) a, b, c [N, Nm; Table I order].
    """

    duration_s: float
    times_s: NDArray[np.float64]
    unsupported: NDArray[np.float64]
    slope: NDArray[np.float64]
    dynamic: NDArray[np.float64]


def blend_state(
    model: pin.Model, q0: NDArray, q1: NDArray, duration_s: float, t_s: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(q, v [rad/s, m/s], a [rad/s^2, m/s^2]) of the minimum-jerk blend q0 -> q1 at t_s."""
    step = pin.difference(model, q0, q1)
    x = t_s / duration_s
    blend = float(smooth_step(x))
    rate = 30.0 * x**2 * (1.0 - x) ** 2
    curvature = 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)
    q = pin.integrate(model, q0, blend * step)
    return q, step * rate / duration_s, step * curvature / duration_s**2


def _dynamic_joint_torques(
    exo: ExoModel, contacts: tuple[str, ...], q: NDArray, v: NDArray, a: NDArray
) -> NDArray[np.float64]:
    """The 20 joint torques [Nm, N] of M(q) a + C(q, v) v, the soles taking what the base
    needs (:func:`~solver.feasibility.static_load.balancing_wrenches`)."""
    model, data = exo.model, exo.model.createData()
    dynamic = pin.rnea(model, data, q, v, a) - pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    jacobians = sole_jacobians(exo, data, contacts)
    dynamic -= jacobians.T @ balancing_wrenches(jacobians, dynamic[:6])
    return dynamic[6:]


def _limit_of(error: HybridModelError) -> str:
    """The limit a hybrid model's refusal names, as the reach checks phrase it."""
    if isinstance(error, ActuatorOutOfRange):
        return f"{error.actuator} stroke (Table I)"
    if isinstance(error, OutOfRange):
        return f"{error.joint} range (Table II)"
    return "loop closure (hybrid model)"


def reference_actuator_forces(problem: Problem) -> ReferenceLoad:
    """a, b, c of the actuator forces along a single-phase problem's minimum-jerk reference.

    Raises ValueError for a problem of more than one phase (the walk; see the module note),
    Infeasible when a posture of the blend is out of the hybrid model's reach (its ends are
    checked when the problem is built, the postures between them here).
    """
    if len(problem.phases) != 1:
        raise ValueError(f"the reference load is for single-phase motions, not {problem.kind}")
    exo = problem.exo
    model = exo.model
    (phase,) = problem.phases
    duration_s = phase.spec.knots * problem.time_step_s
    q0 = problem.x0[: model.nq]
    kinematics = shared_kinematic_model(exo)
    times = np.linspace(0.0, duration_s, SAMPLES)
    rows: dict[str, list[NDArray]] = {"a": [], "b": [], "c": []}
    for t_s in times:
        q, v, a = blend_state(model, q0, phase.posture_target, duration_s, float(t_s))
        try:
            transpose = kinematics.actuator_jacobian(np.asarray(q[7:], dtype=float)).T
        except HybridModelError as error:
            raise Infeasible(
                _limit_of(error),
                f"{problem.kind}: the posture of its reference at t = {t_s:.2f} s is out of "
                f"reach: {error}",
            ) from error
        bare = static_joint_torques(exo, q, phase.soles, phase.spec.contacts, 0.0)
        carried = static_joint_torques(exo, q, phase.soles, phase.spec.contacts, 1.0)
        dynamic = _dynamic_joint_torques(exo, phase.spec.contacts, q, v, a)
        unsupported = np.linalg.solve(transpose, bare)
        rows["a"].append(unsupported)
        rows["b"].append(np.linalg.solve(transpose, carried) - unsupported)
        rows["c"].append(np.linalg.solve(transpose, dynamic))
    return ReferenceLoad(
        duration_s, times, np.array(rows["a"]), np.array(rows["b"]), np.array(rows["c"])
    )
