"""Actuation-space inverse dynamics against Pinocchio's constrained forward dynamics.

Independent of the implementation's projection (review finding 5, /tmp/rev/dyn.py): the
spanning tree with a 3D contact constraint for every cut joint, driven by the actuator forces
u on the actuated joints, the base residual on the free flyer and the contact wrenches through
the frame Jacobians (J_LOCAL^T w), must move with the ydd and base acceleration that u was
computed for. The virtual-power test cannot see a wrong g; this one can.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from solver.hybrid import HybridModel, actuation_inverse_dynamics_details


@pytest.fixture(scope="module")
def constrained(hybrid: HybridModel) -> tuple:
    """Pinocchio data and one CONTACT_3D constraint per cut joint (frames of the URDF)."""
    model = hybrid.model
    models = pin.StdVec_RigidConstraintModel()
    for sub in hybrid.submechanisms:
        for cut in sub.cuts:
            a = model.frames[model.getFrameId(cut.frame_a)]
            b = model.frames[model.getFrameId(cut.frame_b)]
            constraint = pin.RigidConstraintModel(
                pin.ContactType.CONTACT_3D,
                model,
                a.parentJoint,
                a.placement,
                b.parentJoint,
                b.placement,
                pin.ReferenceFrame.LOCAL,
            )
            models.append(constraint)
    datas = pin.StdVec_RigidConstraintData()
    for constraint in models:
        datas.append(constraint.createData())
    data = model.createData()
    pin.initConstraintDynamics(model, data, models, datas)
    return data, models, datas


def _forward(
    hybrid: HybridModel,
    constrained: tuple,
    q: np.ndarray,
    v: np.ndarray,
    base_residual: np.ndarray,
    u: np.ndarray,
    wrenches: dict,
) -> np.ndarray:
    """Accelerations (free flyer + tree) of the closed-loop robot under these forces."""
    data, models, datas = constrained
    model = hybrid.model
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    tau = np.zeros(model.nv)
    tau[:6] = base_residual
    tau[6 + hybrid.actuated_index] = u
    for name, wrench in wrenches.items():
        J = pin.getFrameJacobian(model, data, model.getFrameId(name), pin.ReferenceFrame.LOCAL)
        tau += J.T @ wrench
    return pin.constraintDynamics(
        model, data, q, v, tau, models, datas, pin.ProximalSettings(1e-15, 1e-12, 1000)
    )


def test_constrained_forward_dynamics_recovers_ydd(
    hybrid: HybridModel, constrained: tuple, samples: np.ndarray
) -> None:
    rng = np.random.default_rng(31)
    worst_ydd, worst_base, worst_without_g = 0.0, 0.0, np.inf
    for y in samples[:40]:
        yd, ydd = rng.normal(size=20), rng.normal(size=20)
        base_q = pin.SE3ToXYZQUAT(pin.SE3.Random())
        base_v, base_a = rng.normal(size=6), rng.normal(size=6)
        wrenches = {"right_sole": rng.normal(size=6) * 100, "left_sole": rng.normal(size=6) * 50}
        forces = actuation_inverse_dynamics_details(
            hybrid, base_q, base_v, base_a, y, yd, ydd, wrenches
        )
        motion = hybrid.resolve(y, yd, ydd)
        q, v = np.concatenate([base_q, motion.q]), np.concatenate([base_v, motion.qd])
        a = _forward(hybrid, constrained, q, v, forces.base_residual, forces.u, wrenches)
        worst_ydd = max(worst_ydd, np.abs(a[6:][hybrid.independent_index] - ydd).max())
        worst_base = max(worst_base, np.abs(a[:6] - base_a).max())
        # the check has teeth: forces computed with qdd = G ydd (g dropped) miss ydd
        G, P = hybrid.last_G.copy(), hybrid.last_P.copy()
        tau = pin.rnea(
            hybrid.model,
            hybrid.model.createData(),
            q,
            v,
            np.concatenate([base_a, G @ ydd]),
            hybrid.external_forces(wrenches),
        )
        a = _forward(hybrid, constrained, q, v, tau[:6], P @ tau[6:], wrenches)
        worst_without_g = min(worst_without_g, np.abs(a[6:][hybrid.independent_index] - ydd).max())
    print(
        f"ydd {worst_ydd:.2e}, base acceleration {worst_base:.2e}, "
        f"with g dropped at least {worst_without_g:.2e}"
    )
    assert worst_ydd < 1e-6
    assert worst_base < 1e-7
    assert worst_without_g > 1e-3
