"""Contact-constrained forward dynamics (eq. 5) against a numpy KKT solve of Pinocchio
quantities and against ``pin.forwardDynamics``; its CasADi derivatives against finite
differences."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from solver.symbolic import (
    FrameContact,
    contact_dynamics,
    contact_dynamics_function,
    contact_residuals_function,
    read_tree,
)
from solver.symbolic.configuration import integrate

from .conftest import assert_close, random_states

# Two contacts per model on different branches: one 6D and one 3D, or both soles in 6D.
CONTACT_FRAMES = {
    "humanoid": (("lleg_effector_body", 6), ("rleg_effector_body", 3)),
    "hand_free_flyer": (("drop_tip", 6), ("wrist_tip", 3)),
    "hand_fixed": (("drop_tip", 3), ("wrist_tip", 3)),
    "exoskeleton": (("right_sole", 6), ("left_sole", 6)),
}


def _contacts(model_name: str, baumgarte: bool) -> list[FrameContact]:
    rng = np.random.default_rng(11)
    contacts = []
    for frame, dimension in CONTACT_FRAMES[model_name]:
        gains = (12.0, 3.0) if baumgarte else (0.0, 0.0)
        reference = pin.SE3.Random() if dimension == 6 else rng.normal(size=3)
        contacts.append(FrameContact(frame, dimension, gains, reference if baumgarte else None))
    return contacts


def _kkt_reference(
    model: pin.Model, q: np.ndarray, v: np.ndarray, tau: np.ndarray, contacts: list[FrameContact]
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(a, lambda, Jc, gamma)`` from Pinocchio quantities and a dense numpy KKT solve."""
    data = model.createData()
    pin.computeAllTerms(model, data, q, v)
    M, b = np.triu(data.M) + np.triu(data.M, 1).T, data.nle.copy()
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    rows, drifts = [], []
    for contact in contacts:
        fid = model.getFrameId(contact.frame)
        kp, kd = contact.baumgarte
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)
        velocity = pin.getFrameVelocity(model, data, fid, pin.LOCAL).vector
        oMf = data.oMf[fid]
        if contact.dimension == 6:
            gamma = pin.getFrameAcceleration(model, data, fid, pin.LOCAL).vector + kd * velocity
            if kp:
                gamma += kp * pin.log6(contact.reference.inverse() * oMf).vector
        else:
            J = J[:3]
            gamma = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL).linear
            gamma = gamma + kd * velocity[:3]
            if kp:
                gamma += kp * oMf.rotation.T @ (oMf.translation - contact.reference)
        rows.append(J)
        drifts.append(gamma)
    Jc, gamma = np.vstack(rows), np.concatenate(drifts)
    n = len(gamma)
    kkt = np.block([[M, Jc.T], [Jc, np.zeros((n, n))]])
    solution = np.linalg.solve(kkt, np.concatenate([tau - b, -gamma]))
    return solution[: model.nv], -solution[model.nv :], Jc, gamma


@pytest.mark.parametrize("baumgarte", [False, True], ids=["plain", "baumgarte"])
def test_contact_dynamics_matches_kkt(model: pin.Model, model_name: str, baumgarte: bool) -> None:
    contacts = _contacts(model_name, baumgarte)
    floating = model.joints[1].shortname() == "JointModelFreeFlyer"
    function = contact_dynamics_function(model, contacts, "floating_base" if floating else "full")
    data = model.createData()
    for s in random_states(model):
        tau = np.concatenate([np.zeros(6), s.tau[6:]]) if floating else s.tau
        a_ref, forces_ref, Jc, gamma = _kkt_reference(model, s.q, s.v, tau, contacts)
        a, forces = function(s.q, s.v, tau[6:] if floating else tau)
        assert_close(a, a_ref)
        assert_close(forces, forces_ref)
        a_pin = pin.forwardDynamics(model, data, s.q, s.v, tau, Jc, gamma, 0.0)
        assert_close(a, a_pin)
        assert_close(forces, data.lambda_c)


def test_no_contact_is_free_dynamics(model: pin.Model) -> None:
    function = contact_dynamics_function(model, [])
    data = model.createData()
    for s in random_states(model, n=5):
        assert_close(function(s.q, s.v, s.tau)[0], pin.aba(model, data, s.q, s.v, s.tau))


def test_contact_dynamics_derivatives_match_finite_differences(
    model: pin.Model, model_name: str
) -> None:
    """CasADi's Jacobians of (a, forces) w.r.t. (dq, v, tau), with q ⊕ dq at dq = 0, against
    central differences (step 1e-6, tolerance 1e-5 relative)."""
    tree = read_tree(model)
    contacts = _contacts(model_name, baumgarte=True)
    q, dq = ca.SX.sym("q", model.nq), ca.SX.sym("dq", model.nv)
    v, tau = ca.SX.sym("v", model.nv), ca.SX.sym("tau", model.nv)
    a, forces = contact_dynamics(tree, integrate(tree, q, dq), v, tau, contacts)
    x = ca.vertcat(dq, v, tau)
    outputs = ca.vertcat(a, forces)
    value = ca.Function("value", [q, x], [outputs])
    jacobian = ca.Function("jacobian", [q, x], [ca.jacobian(outputs, x)])
    for s in random_states(model, n=2):
        x0 = np.concatenate([np.zeros(model.nv), s.v, s.tau])
        h, columns = 1e-6, []
        for j in range(x0.size):
            step = np.zeros(x0.size)
            step[j] = h
            plus, minus = value(s.q, x0 + step), value(s.q, x0 - step)
            columns.append(np.asarray((plus - minus) / (2 * h)).ravel())
        assert_close(jacobian(s.q, x0), np.column_stack(columns), tol=1e-5)


def test_residuals_vanish_at_the_solution_and_match_pinocchio(
    model: pin.Model, model_name: str
) -> None:
    contacts = _contacts(model_name, baumgarte=True)
    solve = contact_dynamics_function(model, contacts)
    residuals = contact_residuals_function(model, contacts)
    data = model.createData()
    for s in random_states(model):
        a, forces = solve(s.q, s.v, s.tau)
        dynamics, constraint = residuals(s.q, s.v, a, s.tau, forces)
        scale = max(1.0, float(np.max(np.abs(np.asarray(forces)))))
        assert_close(dynamics, np.zeros(model.nv), tol=1e-9 * scale)
        assert_close(constraint, np.zeros(constraint.shape[0]))
        # Away from the solution: M a + b - tau - Jc^T lambda and Jc a + gamma from Pinocchio.
        _, _, Jc, gamma = _kkt_reference(model, s.q, s.v, s.tau, contacts)
        lam = np.random.default_rng(0).normal(size=Jc.shape[0])
        dynamics, constraint = residuals(s.q, s.v, s.a, s.tau, lam)
        expected = pin.rnea(model, data, s.q, s.v, s.a) - s.tau - Jc.T @ lam
        assert_close(dynamics, expected)
        assert_close(constraint, Jc @ s.a + gamma)
