"""CasADi functions of the whole hybrid model, stacked as in paper eqs. (1)-(3).

- The **kernels** of the compiled real-time cycle (`solver.hybrid.cycle_driver_c`), SX:
  ``S1_spine_gamma(y, yd, ydd) -> q, qd, qdd, G, J, det J`` (the spine's closed form,
  gamma_1,a, with its twist Jacobian), ``S1_spine_inverse_phi(q) -> phi`` and, for every
  numerical submechanism (gamma_i,n), ``<name>_inverse_phiK(q) -> phi, K_u, K_y`` and
  ``<name>_inverse_kk(q, qd) -> k`` in its local joint order. The C driver runs the Newton
  iterations, the solves and the dynamics on them.
- ``forward_step(act, q_warm) -> q, residual``: Newton steps with the actuated joints fixed
  (forward kinematics of the parallel mechanisms, the spine included), each limited to
  ``FORWARD_MAX_STEP`` per joint.
- ``implicit(q, qd) -> phi, K, k``: the stacked implicit constraints, for checks.

Vectors over spanning-tree joints use the joint order of spanning_tree.urdf (Pinocchio's);
y and act use the tree-abstraction and Table I orders, in which the submechanisms are
contiguous blocks S1..S7, so G and P are block-diagonal up to that joint permutation.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from solver.hybrid.loop_closure import LoopClosure
from solver.hybrid.spanning_tree import SpanningTree
from solver.hybrid.spine_stewart import StewartLayout, gamma_sx, twist_jacobian_sx

FORWARD_MAX_STEP = 0.05  # m or rad per forward-kinematics Newton step


@dataclass(frozen=True)
class HybridFunctions:
    """What the library is generated from: the cycle's SX kernels (``kernels[i]`` of S_i:
    spine gamma and phi, otherwise phiK and kk) and the functions Python calls."""

    kernels: tuple[tuple[ca.Function, ca.Function], ...]
    forward: ca.Function
    implicit: ca.Function

    @property
    def all(self) -> list[ca.Function]:
        """Every function, in the order of the generated source."""
        return [f for pair in self.kernels for f in pair] + [self.forward, self.implicit]

    @property
    def called(self) -> list[ca.Function]:
        """The functions called from Python through `compiled.CompiledFunction`."""
        return [self.forward, self.implicit]


def _spine_function(spine: StewartLayout) -> ca.Function:
    """Closed-form q, qd, qdd, G of the spine (exact derivatives), twist Jacobian J, det J."""
    y, yd, ydd = (ca.SX.sym(s, 6) for s in ("y", "yd", "ydd"))
    q = gamma_sx(spine, y)
    G = ca.jacobian(q, y)
    qd = G @ yd
    qdd = G @ ydd + ca.jtimes(qd, y, yd)
    J = twist_jacobian_sx(spine, y)
    dense = ca.densify
    return ca.Function(
        "S1_spine_gamma",
        [y, yd, ydd],
        [dense(q), dense(qd), dense(qdd), dense(G), dense(J), ca.det(J)],
    )


def build_functions(
    tree: SpanningTree, joint_order: tuple[str, ...], spine: StewartLayout
) -> HybridFunctions:
    """The CasADi functions described in the module docstring."""
    internal = [name for sub in tree.submechanisms for name in sub.joint_names]
    to_urdf = [internal.index(name) for name in joint_order]
    where = {name: i for i, name in enumerate(joint_order)}
    n = len(joint_order)
    act_in = ca.MX.sym("act", 20)
    q_warm, q_in, qd_in = (ca.MX.sym(s, n) for s in ("q_warm", "q", "qd"))
    parts: dict[str, list[ca.MX]] = {key: [] for key in ("fk", "fk_res", "phi", "K", "k")}
    kernels = []
    y_start = 0
    for sub in tree.submechanisms:
        m = len(sub.independent)
        a_l = act_in[y_start : y_start + m]
        y_start += m
        local = [where[name] for name in sub.joint_names]
        inverse = LoopClosure(sub, sub.independent)
        if sub.kind == "6UPS":
            q_sym = ca.SX.sym("q", len(local))
            phi = ca.Function(f"{sub.name}_inverse_phi", [q_sym], [inverse.phi(q_sym)])
            kernels.append((_spine_function(spine), phi))
        else:
            kernels.append(inverse.kernels())
        forward = LoopClosure(sub, sub.actuated, "forward")
        u_f = forward.newton_step(a_l, q_warm[local][list(forward.free)], FORWARD_MAX_STEP)
        parts["fk"].append(forward.join(a_l, u_f))
        parts["fk_res"].append(forward.residual(a_l, u_f))
        q_sub, qd_sub = q_in[local], qd_in[local]
        parts["phi"].append(inverse.phi(q_sub))
        parts["K"].append(inverse.K(q_sub))
        parts["k"].append(inverse.k(q_sub, qd_sub))
    dense = ca.densify
    K = ca.diagcat(*parts["K"])[:, to_urdf]
    forward_step = ca.Function(
        "forward_step",
        [act_in, q_warm],
        [dense(ca.vertcat(*parts["fk"])[to_urdf]), dense(ca.vertcat(*parts["fk_res"]))],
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
    return HybridFunctions(tuple(kernels), forward_step, implicit)
