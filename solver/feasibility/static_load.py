"""Static actuator forces of a posture: the load Table I must carry before any motion.

At rest the joints hold gravity against the floor and the harness,
``tau = g(q) - sum_k J_k^T lambda_k - tau_h`` (eq. (2) with qd = qdd = 0), with the sole
wrenches lambda_k the static split of what the harness leaves to the soles
(:mod:`solver.ocp.force_distribution`: the lever rule in double support, the whole load on
the stance sole in single support) and tau_h the harness's generalised force
(:mod:`solver.model.harness`). The 20 actuators carry it through the explicit loop closures
by virtual power, ``u . qd_act = tau_y . yd`` with ``qd_act = G_a yd``, so
``u = G_a^-T tau_y`` (G_a: ``HybridModel.actuator_jacobian``, the 3-motor transmissions of
hips and ankles, the knee linkage and the spine's Stewart map). Both tau and u are affine in
the support fraction s, which :func:`affine_actuator_forces` uses.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from solver.hybrid import shared_kinematic_model
from solver.model import ExoModel
from solver.model.harness import GRAVITY_M_S2, Harness
from solver.ocp.force_distribution import reference_wrenches


def static_joint_torques(
    exo: ExoModel,
    q: NDArray[np.float64],
    soles: Mapping[str, pin.SE3],
    contacts: tuple[str, ...],
    fraction: float,
) -> NDArray[np.float64]:
    """The 20 joint torques/forces [Nm, N] holding posture q at rest with support fraction
    ``fraction``, the soles ``contacts`` (placed at ``soles``) carrying the rest."""
    model, data = exo.model, exo.model.createData()
    weight_n = exo.total_mass_kg() * GRAVITY_M_S2
    tau = pin.computeGeneralizedGravity(model, data, q).copy()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    com = exo.com_m(q)
    wrenches = reference_wrenches(soles, contacts, com, (1.0 - fraction) * weight_n)
    for name, wrench in wrenches.items():
        # The reference is at the sole centre with world axes, the LOCAL_WORLD_ALIGNED dual.
        jacobian = pin.getFrameJacobian(model, data, exo.frame_id(name), pin.LOCAL_WORLD_ALIGNED)
        tau -= jacobian.T @ wrench
    tau -= Harness.of(exo, fraction).generalized_force(exo, q)
    return tau[6:]


def static_actuator_forces(
    exo: ExoModel,
    q: NDArray[np.float64],
    soles: Mapping[str, pin.SE3],
    contacts: tuple[str, ...],
    fraction: float,
) -> NDArray[np.float64]:
    """The 20 actuator forces/torques [N, Nm; Table I order] of posture q at rest."""
    tau_y = static_joint_torques(exo, q, soles, contacts, fraction)
    jacobian = shared_kinematic_model(exo).actuator_jacobian(np.asarray(q[7:], dtype=float))
    return np.linalg.solve(jacobian.T, tau_y)


def affine_actuator_forces(
    exo: ExoModel,
    q: NDArray[np.float64],
    soles: Mapping[str, pin.SE3],
    contacts: tuple[str, ...],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(u_0, du/ds): the static actuator forces are u(s) = u_0 + s du/ds [N, Nm]."""
    unsupported = static_actuator_forces(exo, q, soles, contacts, 0.0)
    carried = static_actuator_forces(exo, q, soles, contacts, 1.0)
    return unsupported, carried - unsupported
