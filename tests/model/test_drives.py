"""The drives' reflected inertia: derived as solver.model.drives says, and in every model."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from solver.hybrid.actuation_dynamics import actuation_inverse_dynamics_details
from solver.hybrid.build import shared_hybrid_model
from solver.model import build_model
from solver.model.drives import JOINT_ARMATURE, MOTOR_SPEED_RAD_S, reflected_inertia
from solver.model.limits import actuators, independent_joint_names


def test_the_joint_armature_is_the_diagonal_of_the_actuators_inertia_at_the_design_pose() -> None:
    exo = build_model()
    hybrid = shared_hybrid_model(exo)
    jacobian = hybrid.actuator_jacobian(np.zeros(20))  # d(actuators)/dy
    reflected = np.diag([reflected_inertia(a) for a in hybrid.actuator_specs])
    expected = np.diag(jacobian.T @ reflected @ jacobian)
    # the table keeps three significant digits
    assert np.array(JOINT_ARMATURE) == pytest.approx(expected, rel=5e-3)


def test_reflected_inertia_is_rotor_inertia_times_the_ratio_squared() -> None:
    hip = next(a for a in actuators() if a.name == "right_hip_motor_1")
    ratio = MOTOR_SPEED_RAD_S / 2.39  # Table I: 2.39 rad/s
    assert reflected_inertia(hip) == pytest.approx(1.0e-5 * ratio**2)
    assert reflected_inertia(hip) == pytest.approx(0.48, abs=0.01)  # docstring's figure


def test_every_model_carries_the_armature_and_its_identity_changes_with_it() -> None:
    exo = build_model()
    assert exo.model.armature[:6] == pytest.approx(np.zeros(6))
    assert exo.model.armature[6:] == pytest.approx(np.array(JOINT_ARMATURE))
    q = pin.neutral(exo.model)
    bare = exo.model.copy()
    bare.armature = np.zeros(bare.nv)
    mass = pin.crba(exo.model, exo.model.createData(), q)
    assert np.diag(mass - pin.crba(bare, bare.createData(), q))[6:] == pytest.approx(
        np.array(JOINT_ARMATURE)
    )
    # URDF cannot carry the armature, so the identity hashes it beside the URDF
    assert replace(exo, model=bare).identity != exo.identity
    assert replace(exo, model=exo.model.copy()).identity == exo.identity
    # the hybrid model lumps the same armature at the same independent joints
    hybrid = shared_hybrid_model(exo)
    for name, armature in zip(independent_joint_names(), JOINT_ARMATURE, strict=True):
        dof = hybrid.model.joints[hybrid.model.getJointId(name)].idx_v
        assert hybrid.model.armature[dof] == armature
    assert np.count_nonzero(hybrid.model.armature) == 20


def test_actuation_inverse_dynamics_holds_the_armature_of_a_joint_acceleration() -> None:
    exo = build_model()
    hybrid = shared_hybrid_model(exo)
    base = (np.array([0, 0, 0, 0, 0, 0, 1.0]), np.zeros(6), np.zeros(6))
    y, yd = np.zeros(20), np.zeros(20)
    still = actuation_inverse_dynamics_details(hybrid, *base, y, yd, np.zeros(20))
    knee = independent_joint_names().index("right_knee")
    ydd = np.zeros(20)
    ydd[knee] = 1.0  # m/s^2
    moving = actuation_inverse_dynamics_details(hybrid, *base, y, yd, ydd)
    # the rigid bodies' share comes on top of the drives' 11.9 kg
    assert moving.tau_independent[knee] - still.tau_independent[knee] > JOINT_ARMATURE[knee]
