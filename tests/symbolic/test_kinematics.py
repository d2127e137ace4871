"""Placements, frame velocities/accelerations, Jacobians and CoM against Pinocchio, and
every frame Jacobian against finite differences of our own placements."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from solver.symbolic import (
    center_of_mass_function,
    frame_acceleration_function,
    frame_jacobian_function,
    frame_placement_function,
    frame_placements_function,
    frame_velocity_function,
    joint_placements_function,
    total_mass,
)

from .conftest import assert_close, random_states, sample_frames

REFERENCES = (pin.LOCAL, pin.WORLD, pin.LOCAL_WORLD_ALIGNED)


def test_placements(model: pin.Model) -> None:
    data = model.createData()
    joints, frames = joint_placements_function(model), frame_placements_function(model)
    for state in random_states(model):
        pin.framesForwardKinematics(model, data, state.q)
        for ours, theirs in zip(joints(state.q), data.oMi, strict=True):
            assert_close(ours, theirs.homogeneous)
        for ours, theirs in zip(frames(state.q), data.oMf, strict=True):
            assert_close(ours, theirs.homogeneous)


@pytest.mark.parametrize("reference", REFERENCES, ids=str)
def test_frame_motion(model: pin.Model, reference: pin.ReferenceFrame) -> None:
    data = model.createData()
    for frame_id in sample_frames(model):
        velocity = frame_velocity_function(model, frame_id, reference)
        spatial = frame_acceleration_function(model, frame_id, reference)
        classical = frame_acceleration_function(model, frame_id, reference, classical=True)
        jacobian = frame_jacobian_function(model, frame_id, reference)
        for s in random_states(model):
            pin.forwardKinematics(model, data, s.q, s.v, s.a)
            pin.updateFramePlacements(model, data)
            theirs_v = pin.getFrameVelocity(model, data, frame_id, reference).vector
            assert_close(velocity(s.q, s.v), theirs_v)
            theirs_a = pin.getFrameAcceleration(model, data, frame_id, reference).vector
            assert_close(spatial(s.q, s.v, s.a), theirs_a)
            theirs_c = pin.getFrameClassicalAcceleration(model, data, frame_id, reference)
            assert_close(classical(s.q, s.v, s.a), theirs_c.vector)
            theirs_J = pin.computeFrameJacobian(model, data, s.q, frame_id, reference)
            assert_close(jacobian(s.q), theirs_J)


def _finite_difference_local_jacobian(model: pin.Model, frame_id: int, q: np.ndarray) -> np.ndarray:
    """Central differences of ``log6(oMf(q)^{-1} oMf(q ⊕ h e_j)) / h`` with our placement."""
    placement = frame_placement_function(model, frame_id)

    def oMf(qq: np.ndarray) -> pin.SE3:
        R, p = placement(qq)
        return pin.SE3(np.asarray(R), np.asarray(p).ravel())

    h, base, columns = 1e-6, oMf(q), []
    for j in range(model.nv):
        step = np.zeros(model.nv)
        step[j] = h
        plus = pin.log6(base.inverse() * oMf(pin.integrate(model, q, step))).vector
        minus = pin.log6(base.inverse() * oMf(pin.integrate(model, q, -step))).vector
        columns.append((plus - minus) / (2 * h))
    return np.column_stack(columns)


def test_frame_jacobians_match_finite_differences(model: pin.Model) -> None:
    for frame_id in sample_frames(model):
        functions = {r: frame_jacobian_function(model, frame_id, r) for r in REFERENCES}
        placement = frame_placement_function(model, frame_id)
        for s in random_states(model, n=3):
            J_local = _finite_difference_local_jacobian(model, frame_id, s.q)
            R, p = (np.asarray(x) for x in placement(s.q))
            oMf = pin.SE3(R, p.ravel())
            rotate = np.kron(np.eye(2), R)
            expected = {
                pin.LOCAL: J_local,
                pin.WORLD: oMf.toActionMatrix() @ J_local,
                pin.LOCAL_WORLD_ALIGNED: rotate @ J_local,
            }
            for reference, function in functions.items():
                assert_close(function(s.q), expected[reference], tol=1e-6)


def test_jacobian_is_the_velocity_derivative(model: pin.Model) -> None:
    frame_id = sample_frames(model)[0]
    velocity = frame_velocity_function(model, frame_id, pin.LOCAL)
    jacobian = frame_jacobian_function(model, frame_id, pin.LOCAL)
    q, v = ca.SX.sym("q", model.nq), ca.SX.sym("v", model.nv)
    dvelocity_dv = ca.Function("dv", [q, v], [ca.jacobian(velocity(q, v), v)])
    for s in random_states(model, n=5):
        assert_close(dvelocity_dv(s.q, s.v), jacobian(s.q))


def test_center_of_mass(model: pin.Model) -> None:
    data = model.createData()
    com = center_of_mass_function(model)
    assert abs(total_mass(model) - pin.computeTotalMass(model)) <= 1e-12 * total_mass(model)
    for s in random_states(model):
        pin.centerOfMass(model, data, s.q, s.v, s.a)
        c, vc, ac = com(s.q, s.v, s.a)
        assert_close(c, data.com[0])
        assert_close(vc, data.vcom[0])
        assert_close(ac, data.acom[0])
