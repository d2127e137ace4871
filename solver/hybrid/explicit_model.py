"""CasADi functions of the whole hybrid model, stacked as in paper eqs. (1)-(3).

- ``resolve_cycle(y, yd, ydd, q_warm, y_warm, G_warm) -> q, qd, qdd, residual, G, act,
  act_d, P, spine_mode``: one real-time cycle of all seven submechanisms, the spine analytic
  (gamma_1,a), the others with ``NEWTON_STEPS`` Newton steps (gamma_i,n) from the
  first-order prediction q_warm + G_warm (y - y_warm) of the previous cycle's solution
  (pass G_warm = 0 for a plain warm start). ``residual`` holds
  ||phi_i(q)|| per submechanism (m), ``act`` the 20 actuator positions (Table I order) and
  ``P = G_a^-T G^T`` the map from spanning-tree joint forces to actuator forces (u = P tau),
  ``spine_mode`` det J and the Frobenius condition number of the spine's twist Jacobian
  (`spine_stewart.assembly_measures`).
- ``forward_step(act, q_warm) -> q, residual``: Newton steps with the actuated joints fixed
  (forward kinematics of the parallel mechanisms, the spine included), each limited to
  ``FORWARD_MAX_STEP`` per joint.
- ``implicit(q, qd) -> phi, K, k``: the stacked implicit constraints, for checks.

Vectors over spanning-tree joints use the joint order of spanning_tree.urdf (Pinocchio's);
y and act use the tree-abstraction and Table I orders, in which the submechanisms are
contiguous blocks S1..S7, so G and P are block-diagonal up to that joint permutation.
"""

from __future__ import annotations

import casadi as ca

from solver.hybrid.loop_closure import LINEAR_SOLVER, LoopClosure
from solver.hybrid.spanning_tree import SpanningTree
from solver.hybrid.spine_stewart import StewartLayout, gamma_sx, twist_jacobian_sx

NEWTON_STEPS = 1
FORWARD_MAX_STEP = 0.05  # m or rad per forward-kinematics Newton step


def _spine_function(spine: StewartLayout) -> ca.Function:
    """Closed-form q, qd, qdd, G of the spine (exact derivatives), twist Jacobian J, det J."""
    y, yd, ydd = (ca.SX.sym(s, 6) for s in ("y", "yd", "ydd"))
    q = gamma_sx(spine, y)
    G = ca.jacobian(q, y)
    qd = G @ yd
    qdd = G @ ydd + ca.jtimes(qd, y, yd)
    J = twist_jacobian_sx(spine, y)
    return ca.Function("S1_spine_gamma", [y, yd, ydd], [q, qd, qdd, G, J, ca.det(J)])


def build_functions(
    tree: SpanningTree, joint_order: tuple[str, ...], spine: StewartLayout
) -> list[ca.Function]:
    """The CasADi functions described in the module docstring."""
    internal = [name for sub in tree.submechanisms for name in sub.joint_names]
    to_urdf = [internal.index(name) for name in joint_order]
    where = {name: i for i, name in enumerate(joint_order)}
    n = len(joint_order)
    y, yd, ydd, act_in = (ca.MX.sym(s, 20) for s in ("y", "yd", "ydd", "act"))
    q_warm, q_in, qd_in = (ca.MX.sym(s, n) for s in ("q_warm", "q", "qd"))
    y_warm, G_warm = ca.MX.sym("y_warm", 20), ca.MX.sym("G_warm", n, 20)
    predicted = q_warm + G_warm @ (y - y_warm)
    parts: dict[str, list[ca.MX]] = {
        key: []
        for key in (
            "q",
            "qd",
            "qdd",
            "res",
            "G",
            "act",
            "act_d",
            "P",
            "fk",
            "fk_res",
            "phi",
            "K",
            "k",
            "spine_mode",
        )
    }
    spine_gamma = _spine_function(spine)
    y_start = 0
    for sub in tree.submechanisms:
        m = len(sub.independent)
        rows = slice(y_start, y_start + m)
        y_start += m
        y_l, yd_l, ydd_l, a_l = y[rows], yd[rows], ydd[rows], act_in[rows]
        local = [where[name] for name in sub.joint_names]
        warm, predicted_l = q_warm[local], predicted[local]
        inverse = LoopClosure(sub, sub.independent)
        if sub.kind == "6UPS":
            q_l, qd_l, qdd_l, G_l, J, det_J = spine_gamma(y_l, yd_l, ydd_l)
            J_inverse = ca.solve(J, ca.MX.eye(6), LINEAR_SOLVER)
            parts["spine_mode"] = [det_J, ca.norm_fro(J) * ca.norm_fro(J_inverse)]
        else:
            u = predicted_l[list(inverse.free)]
            for _ in range(NEWTON_STEPS):
                u = inverse.newton_step(y_l, u)
            q_l = inverse.join(y_l, u)
            explicit = inverse.explicit(y_l, u, yd_l, ydd_l)
            G_l, qd_l, qdd_l = explicit.G, explicit.qd, explicit.qdd
        actuated = [sub.joint_names.index(name) for name in sub.actuated]
        G_a = G_l[actuated, :]
        parts["q"].append(q_l)
        parts["qd"].append(qd_l)
        parts["qdd"].append(qdd_l)
        parts["res"].append(ca.norm_2(inverse.phi(q_l)))
        parts["G"].append(G_l)
        parts["act"].append(q_l[actuated])
        parts["act_d"].append(G_a @ yd_l)
        parts["P"].append(ca.solve(G_a.T, G_l.T, LINEAR_SOLVER))
        forward = LoopClosure(sub, sub.actuated, "forward")
        u_f = warm[list(forward.free)]
        for _ in range(NEWTON_STEPS):
            u_f = forward.newton_step(a_l, u_f, FORWARD_MAX_STEP)
        parts["fk"].append(forward.join(a_l, u_f))
        parts["fk_res"].append(forward.residual(a_l, u_f))
        q_sub, qd_sub = q_in[local], qd_in[local]
        parts["phi"].append(inverse.phi(q_sub))
        parts["K"].append(inverse.K(q_sub))
        parts["k"].append(inverse.k(q_sub, qd_sub))
    stack = lambda key: ca.vertcat(*parts[key])[to_urdf]  # noqa: E731
    dense = ca.densify
    G = ca.diagcat(*parts["G"])[to_urdf, :]
    P = ca.diagcat(*parts["P"])[:, to_urdf]
    K = ca.diagcat(*parts["K"])[:, to_urdf]
    resolve = ca.Function(
        "resolve_cycle",
        [y, yd, ydd, q_warm, y_warm, G_warm],
        [
            dense(stack("q")),
            dense(stack("qd")),
            dense(stack("qdd")),
            dense(ca.vertcat(*parts["res"])),
            dense(G),
            dense(ca.vertcat(*parts["act"])),
            dense(ca.vertcat(*parts["act_d"])),
            dense(P),
            dense(ca.vertcat(*parts["spine_mode"])),
        ],
        ["y", "yd", "ydd", "q_warm", "y_warm", "G_warm"],
        ["q", "qd", "qdd", "residual", "G", "act", "act_d", "P", "spine_mode"],
    )
    forward = ca.Function(
        "forward_step",
        [act_in, q_warm],
        [dense(stack("fk")), dense(ca.vertcat(*parts["fk_res"]))],
        ["act", "q_warm"],
        ["q", "residual"],
    )
    implicit = ca.Function(
        "implicit",
        [q_in, qd_in],
        [dense(ca.vertcat(*parts["phi"])), dense(K), dense(ca.vertcat(*parts["k"]))],
        ["q", "qd"],
        ["phi", "K", "k"],
    )
    return [resolve, forward, implicit]
