"""Contact-constrained forward dynamics, the paper's eq. (5), for rigid frame contacts.

``[[M, Jc^T], [Jc, 0]] [a; -lambda] = [S^T tau - b; -gamma]`` where ``Jc`` stacks the LOCAL
Jacobians of the contact frames (6 rows, or the 3 linear rows for a point contact) and
``gamma = Jcdot v`` their drift, stabilised with Baumgarte gains as crocoddyl's
``ContactModel6D`` / ``ContactModel3D`` with ``pin.LOCAL``:

- 6D: ``gamma = a_f(q, v, 0) + kp log6(oMref^{-1} oMf) + kd v_f`` (spatial, LOCAL);
- 3D: ``gamma = a_f^classical(q, v, 0)_lin + kp R_f^T (p_f - p_ref) + kd v_f,lin``.

Solved by the Schur complement on the tree-sparse Cholesky factor ``M = L^T L``:
``Y = L^{-T} Jc^T``, ``A = Y^T Y = Jc M^{-1} Jc^T``, ``a_0 = M^{-1} (S^T tau - b)``,
``lambda = A^{-1} (-gamma - Jc a_0)``, ``a = a_0 + M^{-1} Jc^T lambda``.
``lambda`` is the force the environment exerts on each contact frame, in that frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np
import pinocchio as pin

from solver.symbolic.cholesky import TreeCholesky, dense_cholesky_solve
from solver.symbolic.configuration import placement_log
from solver.symbolic.dynamics import inverse_dynamics, mass_matrix
from solver.symbolic.errors import InvalidContactError, UnknownActuationError
from solver.symbolic.joints import KinematicTree, read_tree
from solver.symbolic.kinematics import (
    KinematicState,
    forward_kinematics,
    frame_acceleration,
    frame_classical_acceleration,
    frame_jacobian,
    frame_placement,
    frame_velocity,
)
from solver.symbolic.spatial import Matrix, Placement

Actuation = Literal["full", "floating_base"]


@dataclass(frozen=True)
class FrameContact:
    """A rigid contact on a frame, constraining it in its LOCAL frame.

    ``dimension``: 6 (the whole placement, force and moment) or 3 (the origin, force only).
    ``baumgarte``: ``(kp, kd)`` in [1/s^2] and [1/s]; ``kp != 0`` needs ``reference``, the
    target placement `pin.SE3` (6D) or position [m] (3D) in the world.
    """

    frame: str
    dimension: int = 6
    baumgarte: tuple[float, float] = (0.0, 0.0)
    reference: pin.SE3 | np.ndarray | None = None

    def validate(self) -> None:
        """Raise `InvalidContactError` for an inconsistent specification."""
        if self.dimension not in (3, 6):
            raise InvalidContactError(self.frame, f"dimension must be 3 or 6, got {self.dimension}")
        if len(self.baumgarte) != 2:
            raise InvalidContactError(self.frame, "baumgarte must be (kp, kd)")
        if self.baumgarte[0] != 0.0 and self.reference is None:
            raise InvalidContactError(self.frame, "a position gain kp != 0 needs a reference")
        if self.reference is None:
            return
        if self.dimension == 6 and not isinstance(self.reference, pin.SE3):
            raise InvalidContactError(self.frame, "a 6D contact reference must be a pin.SE3")
        if self.dimension == 3 and np.shape(self.reference) != (3,):
            raise InvalidContactError(self.frame, "a 3D contact reference must be a 3-vector")


def _constraint_acceleration(
    tree: KinematicTree, state: KinematicState, contact: FrameContact
) -> Matrix:
    """Stabilised constrained acceleration of one contact, ``Jc a + gamma`` for the state's
    ``a`` (so ``gamma`` itself when ``state`` has ``a = 0``)."""
    frame = tree.frame(contact.frame)
    kp, kd = contact.baumgarte
    velocity = frame_velocity(state, frame, pin.LOCAL)
    oMf = frame_placement(state, frame)
    if contact.dimension == 6:
        gamma = frame_acceleration(state, frame, pin.LOCAL)
        if kp != 0.0:
            error = Placement.from_pinocchio(contact.reference.inverse()).compose(oMf)
            gamma = gamma + kp * placement_log(error.R, error.p)
        return gamma + kd * velocity
    gamma = frame_classical_acceleration(state, frame, pin.LOCAL)[0:3]
    if kp != 0.0:
        gamma = gamma + kp * ca.mtimes(oMf.R.T, oMf.p - ca.DM(contact.reference))
    return gamma + kd * velocity[0:3]


def _contact_rows(
    tree: KinematicTree, state: KinematicState, contact: FrameContact
) -> tuple[Matrix, Matrix]:
    """``(Jc, gamma)`` of one contact; ``state`` must have ``a = 0``."""
    J = frame_jacobian(tree, state, tree.frame(contact.frame), pin.LOCAL)
    rows = J if contact.dimension == 6 else J[0:3, :]
    return rows, _constraint_acceleration(tree, state, contact)


def generalized_forces(tree: KinematicTree, tau: Matrix, actuation: Actuation) -> Matrix:
    """``S^T tau``: ``tau`` itself (``full``) or ``[0_6; tau]`` (``floating_base``)."""
    if actuation == "full":
        return tau
    if actuation == "floating_base":
        return ca.vertcat(ca.DM.zeros(6, 1), tau)
    raise UnknownActuationError(str(actuation), "must be 'full' or 'floating_base'")


def actuated_dimension(tree: KinematicTree, actuation: Actuation) -> int:
    """Size of ``tau`` for ``actuation``; raises `UnknownActuationError` if it does not fit."""
    if actuation == "full":
        return tree.nv
    if actuation == "floating_base":
        root = tree.joints[1] if tree.njoints > 1 else None
        if root is None or root.kind != "free_flyer":
            raise UnknownActuationError(actuation, "the first joint of the model is no free flyer")
        return tree.nv - 6
    raise UnknownActuationError(str(actuation), "must be 'full' or 'floating_base'")


def contact_dynamics(
    tree: KinematicTree,
    q: Matrix,
    v: Matrix,
    tau: Matrix,
    contacts: Sequence[FrameContact],
    actuation: Actuation = "full",
) -> tuple[Matrix, Matrix]:
    """Accelerations ``a`` and stacked contact forces ``lambda`` of eq. (5)."""
    state = forward_kinematics(tree, q, v, ca.DM.zeros(tree.nv, 1))
    factor = TreeCholesky.factor(mass_matrix(tree, state), tree.dof_parent)
    a_free = factor.solve(generalized_forces(tree, tau, actuation) - inverse_dynamics(tree, state))
    if not contacts:
        return a_free, ca.DM.zeros(0, 1)
    rows = [_contact_rows(tree, state, c) for c in contacts]
    Jc = ca.vertcat(*(J for J, _ in rows))
    gamma = ca.vertcat(*(g for _, g in rows))
    Y = ca.horzcat(*(factor.solve_transposed(Jc[r, :].T) for r in range(Jc.shape[0])))
    A = ca.mtimes(Y.T, Y)
    forces = dense_cholesky_solve(A, -gamma - ca.mtimes(Jc, a_free))
    a = a_free + factor.solve_lower(ca.mtimes(Y, forces))
    return a, forces


def contact_residuals(
    tree: KinematicTree,
    q: Matrix,
    v: Matrix,
    a: Matrix,
    tau: Matrix,
    forces: Matrix,
    contacts: Sequence[FrameContact],
    actuation: Actuation = "full",
) -> tuple[Matrix, Matrix]:
    """Residuals of eq. (5) in inverse-dynamics form, zero exactly at its solution:
    ``(M a + b - S^T tau - Jc^T lambda, Jc a + gamma)`` [N m or N; m/s^2, rad/s^2].

    One kinematic pass with the given ``a`` serves both: ``Jc^T lambda`` enters RNEA as
    external forces on the contact bodies, and ``Jc a + gamma`` is the constrained frame
    acceleration itself (spatial for 6D, classical linear for 3D), plus Baumgarte terms.
    """
    state = forward_kinematics(tree, q, v, a)
    wrenches: list[Matrix] = [ca.DM.zeros(6, 1) for _ in range(tree.njoints)]
    residuals, offset = [], 0
    for contact in contacts:
        frame = tree.frame(contact.frame)
        force = forces[offset : offset + contact.dimension]
        offset += contact.dimension
        wrench = force if contact.dimension == 6 else ca.vertcat(force, ca.DM.zeros(3, 1))
        wrenches[frame.parent] = wrenches[frame.parent] + frame.placement.act_force(wrench)
        residuals.append(_constraint_acceleration(tree, state, contact))
    tau_residual = inverse_dynamics(tree, state, ca.horzcat(*wrenches)) - generalized_forces(
        tree, tau, actuation
    )
    return tau_residual, ca.vertcat(*residuals) if residuals else ca.DM.zeros(0, 1)


def contact_residuals_function(
    model: pin.Model,
    contacts: Sequence[FrameContact],
    actuation: Actuation = "full",
    symbol: type = ca.SX,
) -> ca.Function:
    """``contact_residuals(q, v, a, tau, forces) -> (dynamics, constraint)``, see
    `contact_residuals`; ``forces`` laid out as the output of `contact_dynamics_function`.

    Meant for transcriptions that keep ``a`` and ``forces`` as decision variables: its
    derivatives are far smaller than those of the explicit solve.
    """
    tree = read_tree(model)
    for contact in contacts:
        contact.validate()
        tree.frame(contact.frame)
    nu = actuated_dimension(tree, actuation)
    nf = sum(c.dimension for c in contacts)
    q, v, a = symbol.sym("q", tree.nq), symbol.sym("v", tree.nv), symbol.sym("a", tree.nv)
    tau, forces = symbol.sym("tau", nu), symbol.sym("forces", nf)
    dynamics, constraint = contact_residuals(tree, q, v, a, tau, forces, contacts, actuation)
    return ca.Function(
        "contact_residuals",
        [q, v, a, tau, forces],
        [dynamics, constraint],
        ["q", "v", "a", "tau", "forces"],
        ["dynamics", "constraint"],
    )


def contact_dynamics_function(
    model: pin.Model,
    contacts: Sequence[FrameContact],
    actuation: Actuation = "full",
    symbol: type = ca.SX,
) -> ca.Function:
    """``contact_dynamics(q, v, tau) -> (a, forces)`` of eq. (5).

    ``tau`` has nv entries (``full``) or nv - 6 (``floating_base``: ``S^T tau = [0; tau]``).
    ``forces`` stacks the contacts in the given order: ``[f; n]`` [N, N m] for 6D, ``f`` [N]
    for 3D, each in the LOCAL frame of its contact frame (crocoddyl's ``ContactModel*`` with
    ``pin.LOCAL``; ``pin.forwardDynamics``' ``lambda_c``).
    """
    tree = read_tree(model)
    for contact in contacts:
        contact.validate()
        tree.frame(contact.frame)
    nu = actuated_dimension(tree, actuation)
    q, v, tau = symbol.sym("q", tree.nq), symbol.sym("v", tree.nv), symbol.sym("tau", nu)
    a, forces = contact_dynamics(tree, q, v, tau, contacts, actuation)
    return ca.Function(
        "contact_dynamics", [q, v, tau], [a, forces], ["q", "v", "tau"], ["a", "forces"]
    )


__all__ = [
    "Actuation",
    "FrameContact",
    "actuated_dimension",
    "contact_dynamics",
    "contact_dynamics_function",
    "contact_residuals",
    "contact_residuals_function",
    "generalized_forces",
]
