"""Inverse and forward dynamics in the world frame: RNEA, CRBA, tree-sparse Cholesky.

Equation of motion (paper eq. 2, Pinocchio's sign conventions):
``M(q) a + b(q, v) = tau + sum_i J_i^T fext_i``, with ``b = C(q, v) v + g(q)``.
"""

from __future__ import annotations

import casadi as ca
import pinocchio as pin

from solver.symbolic.cholesky import TreeCholesky
from solver.symbolic.joints import KinematicTree, read_tree
from solver.symbolic.kinematics import KinematicState, forward_kinematics
from solver.symbolic.spatial import Matrix, SpatialInertia, cross_force


def world_inertias(tree: KinematicTree, state: KinematicState) -> tuple[SpatialInertia | None, ...]:
    """Inertia of every body about the world origin, in world axes (``None`` for the universe)."""
    return (
        None,
        *(
            SpatialInertia.of_body(j.mass, j.com, j.inertia_com, state.oMi[j.id])
            for j in tree.moving_joints()
        ),
    )


def inverse_dynamics(
    tree: KinematicTree, state: KinematicState, fext: Matrix | None = None
) -> Matrix:
    """RNEA backward pass on a `KinematicState` that has velocities and accelerations.

    Recursion (RBDA Table 5.1, world frame): ``f_i = Y_i (a_i - g) + v_i ×* Y_i v_i - fext_i``,
    ``tau_i = S_i^T sum_{k in subtree(i)} f_k``, plus ``armature_k qdd_k`` on every DoF with
    an armature (as ``pin.rnea``); ``fext`` as in `rnea`.
    """
    inertias = world_inertias(tree, state)
    gravity = ca.DM(tree.gravity)
    forces: list[Matrix] = [ca.DM.zeros(6, 1)] * tree.njoints
    for joint in tree.moving_joints():
        Y, vel = inertias[joint.id], state.v[joint.id]
        f = Y.times(state.a[joint.id] - gravity) + cross_force(vel, Y.times(vel))
        if fext is not None:
            f -= state.oMi[joint.id].act_force(fext[:, joint.id])
        forces[joint.id] = f
    tau: list[Matrix] = [None] * tree.nv
    for joint in reversed(tree.moving_joints()):
        f = forces[joint.id]
        S = state.S[joint.id]
        for k in range(joint.nv):
            dof = joint.idx_v + k
            tau[dof] = ca.dot(S[:, k], f)
            if tree.armature[dof] != 0.0:
                tau[dof] = tau[dof] + float(tree.armature[dof]) * state.qdd[dof]
        forces[joint.parent] = forces[joint.parent] + f
    return ca.vertcat(*tau)


def rnea(
    tree: KinematicTree, q: Matrix, v: Matrix, a: Matrix, fext: Matrix | None = None
) -> Matrix:
    """Joint torques/forces ``tau`` [N m or N] of ``M a + b = tau + J^T fext``, as ``pin.rnea``.

    ``fext`` (6 x njoints, optional) holds in column ``i`` the external force ``[f; n]`` [N, N m]
    applied to the body of joint ``i``, expressed in the frame of joint ``i`` (Pinocchio's
    ``fext[i]``); column 0 (the universe) is ignored, as Pinocchio does.
    """
    return inverse_dynamics(tree, forward_kinematics(tree, q, v, a), fext)


def mass_matrix(tree: KinematicTree, state: KinematicState) -> Matrix:
    """CRBA on a `KinematicState` (only placements and motion subspaces are used).

    Composite inertias ``Yc_i = sum_{k in subtree(i)} Y_k`` (world frame), then
    ``M[j, i] = S_j^T Yc_i S_i`` for ``j`` on the support of ``i`` (RBDA Table 6.2), and the
    armature on the diagonal (as ``pin.crba``).
    """
    composite = list(world_inertias(tree, state))
    for joint in reversed(tree.moving_joints()):
        if joint.parent > 0:
            composite[joint.parent] = composite[joint.parent] + composite[joint.id]
    M = [[ca.DM(0)] * tree.nv for _ in range(tree.nv)]
    for joint in tree.moving_joints():
        S_i = state.S[joint.id]
        F = ca.horzcat(*(composite[joint.id].times(S_i[:, k]) for k in range(joint.nv)))
        for ancestor_id in tree.support(joint.id):
            ancestor = tree.joints[ancestor_id]
            block = ca.mtimes(state.S[ancestor_id].T, F)
            for r in range(ancestor.nv):
                for c in range(joint.nv):
                    M[ancestor.idx_v + r][joint.idx_v + c] = block[r, c]
                    M[joint.idx_v + c][ancestor.idx_v + r] = block[r, c]
    for dof, armature in enumerate(tree.armature):
        if armature != 0.0:
            M[dof][dof] = M[dof][dof] + float(armature)
    return ca.vertcat(*(ca.horzcat(*row) for row in M))


def crba(tree: KinematicTree, q: Matrix) -> Matrix:
    """Joint-space inertia matrix ``M(q)`` [kg, kg m, kg m^2] (nv x nv, full symmetric), as
    ``pin.crba`` with its lower triangle filled."""
    return mass_matrix(tree, forward_kinematics(tree, q))


def nonlinear_effects(tree: KinematicTree, q: Matrix, v: Matrix) -> Matrix:
    """Coriolis, centrifugal and gravity torques ``b = C v + g``, as ``pin.nonLinearEffects``."""
    return rnea(tree, q, v, ca.DM.zeros(tree.nv, 1))


def generalized_gravity(tree: KinematicTree, q: Matrix) -> Matrix:
    """Gravity torques ``g(q)``, as ``pin.computeGeneralizedGravity``."""
    zeros = ca.DM.zeros(tree.nv, 1)
    return rnea(tree, q, zeros, zeros)


def forward_dynamics(tree: KinematicTree, q: Matrix, v: Matrix, tau: Matrix) -> Matrix:
    """Joint accelerations ``a = M^{-1} (tau - b)`` [rad/s^2 or m/s^2], as ``pin.aba``.

    Solved with the tree-sparse Cholesky factor of the CRBA mass matrix (see `cholesky`);
    one kinematic pass with ``a = 0`` serves both ``M`` and ``b``.
    """
    state = forward_kinematics(tree, q, v, ca.DM.zeros(tree.nv, 1))
    factor = TreeCholesky.factor(mass_matrix(tree, state), tree.dof_parent)
    return factor.solve(tau - inverse_dynamics(tree, state))


def rnea_function(
    model: pin.Model, with_external_forces: bool = False, symbol: type = ca.SX
) -> ca.Function:
    """``rnea(q, v, a[, fext]) -> tau`` as ``pin.rnea(model, data, q, v, a[, fext])``.

    ``fext`` is 6 x njoints: column ``i`` is ``fext[i]`` (local frame of joint ``i``).
    """
    tree = read_tree(model)
    q, v, a = symbol.sym("q", tree.nq), symbol.sym("v", tree.nv), symbol.sym("a", tree.nv)
    if not with_external_forces:
        return ca.Function("rnea", [q, v, a], [rnea(tree, q, v, a)], ["q", "v", "a"], ["tau"])
    fext = symbol.sym("fext", 6, tree.njoints)
    return ca.Function(
        "rnea_fext", [q, v, a, fext], [rnea(tree, q, v, a, fext)], ["q", "v", "a", "fext"], ["tau"]
    )


def mass_matrix_function(model: pin.Model, symbol: type = ca.SX) -> ca.Function:
    """``mass_matrix(q) -> M`` (nv x nv, full symmetric) as ``pin.crba``."""
    tree = read_tree(model)
    q = symbol.sym("q", tree.nq)
    return ca.Function("mass_matrix", [q], [crba(tree, q)], ["q"], ["M"])


def nonlinear_effects_function(model: pin.Model, symbol: type = ca.SX) -> ca.Function:
    """``nonlinear_effects(q, v) -> b`` as ``pin.nonLinearEffects``."""
    tree = read_tree(model)
    q, v = symbol.sym("q", tree.nq), symbol.sym("v", tree.nv)
    b = nonlinear_effects(tree, q, v)
    return ca.Function("nonlinear_effects", [q, v], [b], ["q", "v"], ["b"])


def gravity_function(model: pin.Model, symbol: type = ca.SX) -> ca.Function:
    """``gravity(q) -> g`` as ``pin.computeGeneralizedGravity``."""
    tree = read_tree(model)
    q = symbol.sym("q", tree.nq)
    return ca.Function("gravity", [q], [generalized_gravity(tree, q)], ["q"], ["g"])


def forward_dynamics_function(model: pin.Model, symbol: type = ca.SX) -> ca.Function:
    """``forward_dynamics(q, v, tau) -> a`` as ``pin.aba``."""
    tree = read_tree(model)
    q, v, tau = symbol.sym("q", tree.nq), symbol.sym("v", tree.nv), symbol.sym("tau", tree.nv)
    a = forward_dynamics(tree, q, v, tau)
    return ca.Function("forward_dynamics", [q, v, tau], [a], ["q", "v", "tau"], ["a"])


__all__ = [
    "crba",
    "forward_dynamics",
    "forward_dynamics_function",
    "generalized_gravity",
    "gravity_function",
    "inverse_dynamics",
    "mass_matrix",
    "mass_matrix_function",
    "nonlinear_effects",
    "nonlinear_effects_function",
    "rnea",
    "rnea_function",
    "world_inertias",
]
