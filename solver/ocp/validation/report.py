"""Validation of any trajectory, whichever backend made it: numbers, limits, pass or fail.

Every check is recomputed here from the trajectory arrays with Pinocchio, never taken from
the solver. A check is ``{"value", "limit", "passed"}``; names ending in ``_margin*`` or
starting with ``min_`` pass when value >= limit, all others when value <= limit, except
``solver_converged`` (1 when the backend reported convergence, passes at >= 1): a
non-converged solve is never a validated motion, whatever its other numbers.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.model import ExoModel
from solver.model.harness import Harness
from solver.model.support import margin_in_polygon_m, support_polygon_m
from solver.ocp.validation.actuator_checks import actuator_checks
from solver.ocp.validation.balance_checks import balance_checks, motion_params
from solver.ocp.validation.replay_checks import replay_checks
from solver.ocp.validation.smoothness_checks import smoothness_checks
from solver.trajectory.trajectory import Trajectory

TARGET_TOLERANCE_M = 0.01  # CoM and foot targets, issue 4 ("within 1 cm")
POSTURE_TOLERANCE = 0.02  # final posture error for stand [m or rad]
RANGE_TOLERANCE = 1e-4  # joint range overshoot [m or rad]
VELOCITY_TOLERANCE = 1e-3  # joint velocity overshoot [m/s or rad/s]
TORQUE_TOLERANCE = 1e-6  # joint effort overshoot [N or Nm]
DYNAMICS_TOLERANCE_N = 0.5  # eq. (2) residual [N or Nm], ~0.15 % of the weight
INTEGRATION_TOLERANCE = 1e-6  # q[k+1] vs q[k] (+) v[k+1] dt [m or rad]
ACCELERATION_TOLERANCE = 1e-6  # a[k] vs (v[k+1] - v[k]) / dt [m/s^2 or rad/s^2]
DRIFT_TOLERANCE_M = 2e-3  # sole motion while in contact [m]
FINAL_SPEED_TOLERANCE = 0.05  # |v_N| at the end of the motion [m/s or rad/s]
Check = dict[str, Any]


def check(value: float, limit: float, at_least: bool = False) -> Check:
    """One check result; ``at_least`` for margins and minima."""
    value = float(value)
    passed = value >= limit if at_least else value <= limit
    return {"value": value, "limit": float(limit), "passed": bool(passed)}


def _joint_checks(exo: ExoModel, traj: Trajectory) -> dict[str, Check]:
    model = exo.model
    joints_q = traj.q[:, 7:]
    over = np.maximum(
        joints_q - model.upperPositionLimit[7:], model.lowerPositionLimit[7:] - joints_q
    )
    speed_over = np.abs(traj.v[:, 6:]) - model.velocityLimit[6:]
    torque_over = np.abs(traj.tau) - model.effortLimit[6:]
    return {
        "joint_range_violation": check(max(over.max(), 0.0), RANGE_TOLERANCE),
        "joint_velocity_violation": check(max(speed_over.max(), 0.0), VELOCITY_TOLERANCE),
        "torque_limit_violation": check(max(torque_over.max(), 0.0), TORQUE_TOLERANCE),
    }


def dynamics_residual(exo: ExoModel, traj: Trajectory) -> NDArray[np.float64]:
    """Per interval, max |M a + b - S^T tau - sum_k J_k^T f_k - tau_h| of eq. (2), [N or Nm].

    J_k is the world-aligned Jacobian of sole k at its centre, the dual of the stored wrench;
    tau_h the harness's generalised force (``body_weight_support``, solver.model.harness).
    """
    model, data = exo.model, exo.model.createData()
    harness = Harness.of(exo, motion_params(traj).body_weight_support)
    ids = [exo.frame_id(name) for name in traj.sole_frames]
    residual = np.zeros(traj.knots)
    for k in range(traj.knots):
        q, v = traj.q[k], traj.v[k]
        generalized = pin.rnea(model, data, q, v, traj.a[k]).copy()
        generalized[6:] -= traj.tau[k]
        generalized -= harness.generalized_force(exo, q)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for index, frame_id in enumerate(ids):
            if traj.in_contact[k, index]:
                jac = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)
                generalized -= jac.T @ traj.contact_wrench[k, index]
        residual[k] = np.abs(generalized).max()
    return residual


def integration_residual(exo: ExoModel, traj: Trajectory) -> NDArray[np.float64]:
    """Per interval, max |q[k+1] (-) (q[k] (+) v[k+1] dt_k)| in [m or rad].

    The semi-implicit Euler step both backends integrate (docs/trajectory-format.md), with
    dt_k = time_s[k+1] - time_s[k]; (+) and (-) are Pinocchio's integrate and difference.
    """
    model = exo.model
    dt = np.diff(traj.time_s)
    return np.array(
        [
            np.abs(
                pin.difference(
                    model, pin.integrate(model, traj.q[k], traj.v[k + 1] * dt[k]), traj.q[k + 1]
                )
            ).max()
            for k in range(traj.knots)
        ]
    )


def acceleration_residual(traj: Trajectory) -> float:
    """max |a[k] - (v[k+1] - v[k]) / dt_k| over the intervals, in [m/s^2 or rad/s^2]."""
    dt = np.diff(traj.time_s)[:, None]
    return float(np.abs(traj.a - np.diff(traj.v, axis=0) / dt).max())


def _consistency_checks(exo: ExoModel, traj: Trajectory) -> dict[str, Check]:
    return {
        "integration_residual": check(integration_residual(exo, traj).max(), INTEGRATION_TOLERANCE),
        "acceleration_residual": check(acceleration_residual(traj), ACCELERATION_TOLERANCE),
    }


def _contact_checks(exo: ExoModel, traj: Trajectory) -> dict[str, Check]:
    """Unilateral contact and sole drift; then the motion's balance margins (CoP from the
    edges, friction share, normal-force bounds, load split, sole height)."""
    model, data = exo.model, exo.model.createData()
    min_fz, drift = np.inf, 0.0
    anchors: dict[int, pin.SE3] = {}
    for k in range(traj.knots):
        pin.framesForwardKinematics(model, data, traj.q[k + 1])
        for index, name in enumerate(traj.sole_frames):
            if not traj.in_contact[k, index]:
                anchors.pop(index, None)
                continue
            placement = data.oMf[exo.frame_id(name)]
            anchor = anchors.setdefault(index, placement.copy())
            drift = max(drift, np.linalg.norm(placement.translation - anchor.translation))
            min_fz = min(min_fz, (placement.rotation.T @ traj.contact_wrench[k, index, :3])[2])
    return {
        "min_normal_force_N": check(min_fz, 0.0, at_least=True),
        "contact_drift_m": check(drift, DRIFT_TOLERANCE_M),
        **balance_checks(exo, traj),
    }


def node_support_frames(traj: Trajectory, node: int) -> list[str]:
    """Soles supporting node ``node`` (1..N): those in contact over both neighbouring
    intervals, so the node where a swing starts is held to the stance sole alone."""
    intervals = [k for k in (node - 1, node) if k < traj.knots]
    both = np.all(traj.in_contact[intervals], axis=0)
    return [name for index, name in enumerate(traj.sole_frames) if both[index]]


def com_support_margins_m(exo: ExoModel, traj: Trajectory) -> NDArray[np.float64]:
    """CoM ground projection margin in the support polygon at every node 1..N, in [m]."""
    margins = np.zeros(traj.knots)
    for k in range(traj.knots):
        q = traj.q[k + 1]
        frames = node_support_frames(traj, k + 1)
        margins[k] = margin_in_polygon_m(exo.com_m(q)[:2], support_polygon_m(exo, q, frames))
    return margins


def landing_errors_m(exo: ExoModel, traj: Trajectory) -> NDArray[np.float64]:
    """Per step, distance in [m] of the swing sole at the end of its swing phase (the node
    after the phase's last interval) from its landing target ``targets["landing_m"]``."""
    errors = []
    for label, landing in traj.targets["landing_m"].items():
        node = max(k for k, phase in enumerate(traj.phases) if phase == label) + 1
        position = exo.frame_placement(traj.q[node], landing["frame"]).translation
        errors.append(float(np.linalg.norm(position - np.array(landing["position_m"]))))
    return np.array(errors)


def _target_checks(exo: ExoModel, traj: Trajectory) -> dict[str, Check]:
    targets = traj.targets
    com = np.array([exo.com_m(q) for q in (traj.q[0], traj.q[-1])])
    checks = {
        "com_final_error_m": check(
            np.linalg.norm(com[1] - targets["com_final_m"]), TARGET_TOLERANCE_M
        ),
        "final_speed": check(np.abs(traj.v[-1]).max(), FINAL_SPEED_TOLERANCE),
    }
    if "com_drop_m" in targets:
        drop = com[0, 2] - com[1, 2]
        checks["com_drop_error_m"] = check(abs(drop - targets["com_drop_m"]), TARGET_TOLERANCE_M)
    if "posture_final" in targets:
        error = pin.difference(exo.model, np.array(targets["posture_final"]), traj.q[-1])
        checks["posture_final_error"] = check(np.abs(error).max(), POSTURE_TOLERANCE)
    if targets.get("landing_m"):
        checks["max_landing_error_m"] = check(landing_errors_m(exo, traj).max(), TARGET_TOLERANCE_M)
    for name, expected in targets.get("sole_advance_m", {}).items():
        start, end = (exo.frame_placement(traj.q[i], name).translation for i in (0, -1))
        checks[f"{name}_advance_error_m"] = check(
            np.linalg.norm(end - start - expected), TARGET_TOLERANCE_M
        )
    return checks


def validate(exo: ExoModel, traj: Trajectory) -> dict[str, Any]:
    """Validation report ``{"passed", "checks", "unavailable"}`` of a trajectory.

    The model must be the one the trajectory was made for (same identity).
    """
    if exo.identity != traj.model_identity:
        raise ValueError("trajectory was made for another model (identity mismatch)")
    arrays = (traj.q, traj.v, traj.a, traj.tau, traj.contact_wrench)
    non_finite = sum(int(np.size(a) - np.isfinite(a).sum()) for a in arrays)
    if non_finite:  # a diverged solve: nothing else can be evaluated meaningfully
        return {
            "passed": False,
            "checks": {"non_finite_values": check(non_finite, 0.0)},
            "unavailable": {"all_other_checks": "the trajectory holds NaN or inf"},
        }
    checks = {
        **_joint_checks(exo, traj),
        **_consistency_checks(exo, traj),
        "dynamics_residual": check(dynamics_residual(exo, traj).max(), DYNAMICS_TOLERANCE_N),
        **_contact_checks(exo, traj),
        **_target_checks(exo, traj),
    }
    if traj.kind == "walk":
        checks["min_com_support_margin_m"] = check(
            com_support_margins_m(exo, traj).min(), 0.0, at_least=True
        )
    checks["solver_converged"] = check(1.0 if traj.stats.converged else 0.0, 1.0, at_least=True)
    checks.update(smoothness_checks(traj))
    hybrid, unavailable = actuator_checks(exo, traj)
    checks.update(hybrid)
    checks.update(replay_checks(exo, traj))
    return {
        "passed": all(item["passed"] for item in checks.values()),
        "checks": checks,
        "unavailable": unavailable,
    }
