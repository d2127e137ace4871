"""Inverse dynamics in actuation space (paper Sec. II-C, "including inverse dynamics").

Spanning-tree inverse dynamics tau_q = RNEA(q, qd, qdd, f_ext) at (q, qd, qdd) from the
explicit constraints, projected onto the independent joints, tau_y = G^T tau_q, and mapped
to the actuators by virtual power, u . qd_act = tau_y . yd with qd_act = G_a yd:

    u = G_a^-T G^T tau_q = P tau_q.

Base: Pinocchio's free flyer (q: xyz + quaternion xyzw; v, a: linear then angular, in the
base frame). Contact wrenches: frame name -> 6D wrench (force N, torque Nm) acting on the
robot, expressed in that frame (LOCAL). The six base components of tau_q are the residual
base wrench, zero when the contact wrenches balance the motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from solver.hybrid.errors import InvalidInput
from solver.hybrid.hybrid_model import HybridModel
from solver.hybrid.input_checks import real_vector as _vector


@dataclass(frozen=True)
class ActuationForces:
    """Actuator forces/torques u (20, N or Nm, Table I order), tau_y (20), base residual (6)."""

    u: np.ndarray
    tau_independent: np.ndarray
    base_residual: np.ndarray


def actuation_inverse_dynamics_details(
    hybrid: HybridModel,
    base_q: object,
    base_v: object,
    base_a: object,
    y: object,
    yd: object,
    ydd: object,
    contact_wrenches: dict[str, object] | None = None,
) -> ActuationForces:
    """u, tau_y and the base residual for a floating-base motion (see module docstring)."""
    base_q = _vector("base_q", base_q, 7)
    if abs(np.linalg.norm(base_q[3:]) - 1.0) > 1e-6:
        raise InvalidInput("base_q", "the quaternion (x, y, z, w) must have unit norm")
    q, v, a = hybrid.tree_motion(
        y, yd, ydd, (base_q, _vector("base_v", base_v, 6), _vector("base_a", base_a, 6))
    )
    tau = pin.rnea(hybrid.model, hybrid.data, q, v, a, hybrid.external_forces(contact_wrenches))
    P, G = hybrid.last_P, hybrid.last_G
    return ActuationForces(P @ tau[6:], G.T @ tau[6:], tau[:6].copy())


def actuation_inverse_dynamics(
    hybrid: HybridModel,
    base_q: object,
    base_v: object,
    base_a: object,
    y: object,
    yd: object,
    ydd: object,
    contact_wrenches: dict[str, object] | None = None,
) -> np.ndarray:
    """The 20 actuator forces/torques (N, Nm; Table I order) for a floating-base motion."""
    return actuation_inverse_dynamics_details(
        hybrid, base_q, base_v, base_a, y, yd, ydd, contact_wrenches
    ).u


def actuation_inverse_dynamics_fixed(
    hybrid: HybridModel, y: object, yd: object, ydd: object
) -> np.ndarray:
    """Actuator forces/torques with the pelvis fixed upright (gravity along -z of the pelvis).

    The 1 kHz variant: no contact, no base motion; one resolution, one RNEA, one product.
    """
    q, v, a = hybrid.tree_motion(y, yd, ydd)
    return hybrid.last_P @ pin.rnea(hybrid.model, hybrid.data, q, v, a)[6:]
