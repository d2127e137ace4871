"""Static actuator forces of a posture: the load Table I must carry before any motion.

At rest the joints hold gravity against the floor and the harness,
``tau = g(q) - sum_k J_k^T lambda_k - tau_h`` (eq. (2) with qd = qdd = 0), with the sole
wrenches lambda_k the static split of what the harness leaves to the soles
(:mod:`solver.ocp.force_distribution`: the lever rule in double support, the whole load on
the stance sole in single support) and tau_h the harness's generalised force
(:mod:`solver.model.harness`). Where the harness's attachments do not sit above the CoM
(they are placed above the standing posture's, so in the sitting start they pull behind
it), the split leaves a moment on the floating base; the soles take it as well
(:func:`balancing_wrenches`: the least-norm extra wrench, a moment weighted as a force times
MOMENT_ARM_M), so the base rows of eq. (2) vanish. The 20 actuators carry it through the
explicit loop closures by virtual power, ``u . qd_act = tau_y . yd`` with ``qd_act = G_a yd``, so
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

MOMENT_ARM_M = 0.05  # weight of a sole moment against a sole force in the balancing split [m]


def sole_jacobians(exo: ExoModel, data: pin.Data, names: tuple[str, ...]) -> NDArray[np.float64]:
    """Stacked LOCAL_WORLD_ALIGNED Jacobians (6 per sole, nv columns) of the soles ``names``
    (joint Jacobians and frame placements of ``data`` already computed)."""
    return np.vstack(
        [
            pin.getFrameJacobian(exo.model, data, exo.frame_id(name), pin.LOCAL_WORLD_ALIGNED)
            for name in names
        ]
    )


def balancing_wrenches(jacobians: NDArray, base_force: NDArray) -> NDArray[np.float64]:
    """Extra sole wrenches w (stacked, 6 per sole) with J_base^T w = base_force (the
    generalised force left on the floating base), least-norm in the metric that weighs a
    moment as a force times MOMENT_ARM_M: a load goes first to shifting force between the
    soles, to their moments (the ankles) only where the soles cannot share it otherwise."""
    base = jacobians[:, :6].T  # (6, 6 n_soles)
    scale = np.tile([1.0, 1.0, 1.0] + [MOMENT_ARM_M**2] * 3, jacobians.shape[0] // 6)
    return scale * (base.T @ np.linalg.solve((base * scale) @ base.T, base_force))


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
    # The reference is at the sole centre with world axes, the LOCAL_WORLD_ALIGNED dual.
    jacobians = sole_jacobians(exo, data, tuple(wrenches))
    tau -= jacobians.T @ np.concatenate(list(wrenches.values()))
    tau -= Harness.of(exo, fraction).generalized_force(exo, q)
    tau -= jacobians.T @ balancing_wrenches(jacobians, tau[:6])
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
