"""RNEA (with external forces), mass matrix, nonlinear effects, gravity and forward dynamics
against Pinocchio; CasADi's derivatives of RNEA against ``pin.computeRNEADerivatives``."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from solver.symbolic import (
    forward_dynamics_function,
    gravity_function,
    mass_matrix_function,
    nonlinear_effects_function,
    read_tree,
    rnea,
    rnea_function,
)
from solver.symbolic.configuration import integrate

from .conftest import assert_close, random_states


def _symmetric(M: np.ndarray) -> np.ndarray:
    return np.triu(M) + np.triu(M, 1).T


def test_rnea(model: pin.Model) -> None:
    data = model.createData()
    plain, with_fext = rnea_function(model), rnea_function(model, with_external_forces=True)
    for s in random_states(model):
        assert_close(plain(s.q, s.v, s.a), pin.rnea(model, data, s.q, s.v, s.a))
        fext = np.column_stack([f.vector for f in s.fext])
        assert_close(with_fext(s.q, s.v, s.a, fext), pin.rnea(model, data, s.q, s.v, s.a, s.fext))


def test_mass_matrix_bias_and_gravity(model: pin.Model) -> None:
    data = model.createData()
    mass_matrix = mass_matrix_function(model)
    bias, gravity = nonlinear_effects_function(model), gravity_function(model)
    for s in random_states(model):
        assert_close(mass_matrix(s.q), _symmetric(pin.crba(model, data, s.q)))
        assert_close(bias(s.q, s.v), pin.nonLinearEffects(model, data, s.q, s.v))
        assert_close(gravity(s.q), pin.computeGeneralizedGravity(model, data, s.q))


def test_mass_matrix_is_the_finite_difference_of_rnea(model: pin.Model) -> None:
    """``M = d tau / d a`` by central differences (exact up to round-off: RNEA is affine in a)."""
    mass_matrix, inverse = mass_matrix_function(model), rnea_function(model)
    h = 1e-3
    for s in random_states(model, n=3):
        columns = []
        for j in range(model.nv):
            step = np.zeros(model.nv)
            step[j] = h
            plus, minus = inverse(s.q, s.v, s.a + step), inverse(s.q, s.v, s.a - step)
            columns.append(np.asarray((plus - minus) / (2 * h)).ravel())
        assert_close(mass_matrix(s.q), np.column_stack(columns), tol=1e-8)


def test_forward_dynamics(model: pin.Model) -> None:
    data = model.createData()
    forward = forward_dynamics_function(model)
    for s in random_states(model):
        assert_close(forward(s.q, s.v, s.tau), pin.aba(model, data, s.q, s.v, s.tau))


def test_rnea_derivatives(model: pin.Model) -> None:
    """AD through our expressions, q perturbed on the manifold as ``q ⊕ dq`` at ``dq = 0``
    (the free-flyer small-angle branch), equals Pinocchio's analytical derivatives."""
    tree = read_tree(model)
    q, dq = ca.SX.sym("q", model.nq), ca.SX.sym("dq", model.nv)
    v, a = ca.SX.sym("v", model.nv), ca.SX.sym("a", model.nv)
    tau = rnea(tree, integrate(tree, q, dq), v, a)
    derivatives = ca.Function(
        "d_rnea", [q, dq, v, a], [ca.jacobian(tau, dq), ca.jacobian(tau, v), ca.jacobian(tau, a)]
    )
    data = model.createData()
    for s in random_states(model, n=10):
        dtau_dq, dtau_dv, dtau_da = pin.computeRNEADerivatives(model, data, s.q, s.v, s.a)
        ours = derivatives(s.q, np.zeros(model.nv), s.v, s.a)
        assert_close(ours[0], dtau_dq)
        assert_close(ours[1], dtau_dv)
        assert_close(ours[2], _symmetric(dtau_da))


def test_mx_symbols_give_the_same_numbers(model: pin.Model) -> None:
    data = model.createData()
    forward = forward_dynamics_function(model, symbol=ca.MX)
    for s in random_states(model, n=3):
        assert_close(forward(s.q, s.v, s.tau), pin.aba(model, data, s.q, s.v, s.tau))
