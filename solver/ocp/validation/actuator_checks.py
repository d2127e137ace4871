"""Actuator-space checks against paper Table I through the full hybrid model.

``solver.hybrid`` (the full series-parallel model) maps independent joints to actuators:
``shared_hybrid_model(exo).actuator_positions(y)``, ``.actuator_velocities(y, yd)`` and
``actuation_inverse_dynamics(hybrid, base_q, base_v, base_a, y, yd, ydd, contact_wrenches)``,
each giving the 20 actuators in ``solver.model.actuators()`` order.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from solver.hybrid import (
    ActuatorOutOfRange,
    HybridModel,
    HybridModelError,
    actuation_inverse_dynamics,
    shared_hybrid_model,
)
from solver.model import ExoModel, actuators
from solver.model.harness import Harness
from solver.trajectory.trajectory import Trajectory


def _limits() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    specs = actuators()
    return (
        np.array([s.lower for s in specs]),
        np.array([s.upper for s in specs]),
        np.array([s.max_velocity for s in specs]),
        np.array([s.limit for s in specs]),
    )


def sole_wrenches_local(exo: ExoModel, traj: Trajectory, k: int) -> dict[str, np.ndarray]:
    """Contact wrenches of interval k expressed in their sole frame (hybrid convention)."""
    data = exo.model.createData()
    pin.framesForwardKinematics(exo.model, data, traj.q[k])
    wrenches = {}
    for i, name in enumerate(traj.sole_frames):
        if traj.in_contact[k, i]:
            rotation = data.oMf[exo.frame_id(name)].rotation
            wrench = traj.contact_wrench[k, i]
            wrenches[name] = np.concatenate([rotation.T @ wrench[:3], rotation.T @ wrench[3:]])
    return wrenches


def external_wrenches(
    exo: ExoModel, traj: Trajectory, k: int, harness: Harness
) -> dict[str, np.ndarray]:
    """Sole wrenches of interval k and, with a support, the harness's on the pelvis and the
    backpack link (:mod:`solver.model.harness`), each LOCAL at its frame's origin."""
    wrenches = sole_wrenches_local(exo, traj, k)
    if harness.attachments:
        data = exo.model.createData()
        pin.framesForwardKinematics(exo.model, data, traj.q[k])
        for attachment in harness.attachments:
            rotation = data.oMf[exo.frame_id(attachment.link)].rotation
            wrenches[attachment.link] = attachment.wrench_local(rotation)
    return wrenches


# The Table I checks in actuator space, each with what it lets through [m, m/s, N; rad,
# rad/s, Nm; knots].
TOLERANCE = {
    "actuator_range_violation": 1e-4,
    "actuator_velocity_violation": 1e-3,
    "actuator_force_violation": 1e-3,
    "actuator_unresolved_knots": 0.0,
}
TABLE_I_CHECKS = tuple(TOLERANCE)


def _violations(hybrid: HybridModel, exo: ExoModel, traj: Trajectory) -> dict[str, float]:
    """Worst excess over Table I of actuator range [m, rad], speed [m/s, rad/s] and force
    [N, Nm] over the nodes 0..N (forces over the intervals 0..N-1 only: node N has no
    acceleration or wrench); a node the hybrid model refuses as out of its actuator range
    counts with that excess."""
    lower, upper, speed, effort = _limits()
    harness = Harness.of(exo, float(traj.params.get("body_weight_support", 0.0)))
    worst = dict.fromkeys(TABLE_I_CHECKS, 0.0)
    for k in range(traj.knots + 1):
        y, yd = traj.q[k, 7:], traj.v[k, 6:]
        try:
            position = np.asarray(hybrid.actuator_positions(y), dtype=float)
            velocity = np.asarray(hybrid.actuator_velocities(y, yd), dtype=float)
            force = (
                np.zeros_like(effort)
                if k == traj.knots
                else np.asarray(
                    actuation_inverse_dynamics(
                        hybrid,
                        traj.q[k, :7],
                        traj.v[k, :6],
                        traj.a[k, :6],
                        y,
                        yd,
                        traj.a[k, 6:],
                        external_wrenches(exo, traj, k, harness),
                    ),
                    dtype=float,
                )
            )
        except ActuatorOutOfRange as error:  # the excess is the violation
            excess = max(error.value - error.upper, error.lower - error.value)
            worst["actuator_range_violation"] = max(worst["actuator_range_violation"], excess)
            continue
        except HybridModelError:  # any other refusal: the knot could not be resolved
            worst["actuator_unresolved_knots"] += 1.0
            continue
        for name, value in (
            ("actuator_range_violation", np.maximum(position - upper, lower - position).max()),
            ("actuator_velocity_violation", (np.abs(velocity) - speed).max()),
            ("actuator_force_violation", (np.abs(force) - effort).max()),
        ):
            worst[name] = max(worst[name], float(value))
    return worst


def actuator_checks(exo: ExoModel, traj: Trajectory) -> tuple[dict[str, Any], dict[str, str]]:
    """(checks, unavailable): Table I checks in actuator space; nothing is unavailable."""
    violations = _violations(shared_hybrid_model(exo), exo, traj)

    return (
        {
            name: {
                "value": value,
                "limit": TOLERANCE[name],
                "passed": bool(value <= TOLERANCE[name]),
            }
            for name, value in violations.items()
        },
        {},
    )


def actuator_positions(exo: ExoModel, traj: Trajectory) -> tuple[np.ndarray, tuple[str, ...]]:
    """Actuator positions (N+1, 20) of a trajectory, NaN where the hybrid model refuses a
    configuration, with the Table I names."""
    hybrid = shared_hybrid_model(exo)
    positions = np.full((traj.q.shape[0], len(actuators())), np.nan)
    for k, q in enumerate(traj.q):
        try:
            positions[k] = hybrid.actuator_positions(q[7:])
        except HybridModelError:
            continue  # out of reach: left NaN, reported by the actuator checks
    return positions, tuple(spec.name for spec in actuators())
