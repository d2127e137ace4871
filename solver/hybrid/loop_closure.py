"""Generic numerical resolution of a submechanism's loops as explicit constraints.

Implicit constraints (paper Table I): phi(q) = 0, K qd = 0, K qdd = k with K = dphi/dq and
k = -Kd qd. Splitting q into the fixed joints y (independent, or actuated for forward
kinematics) and the dependent joints u, Newton's method closes the loops,

    u <- u - K_u^-1 phi(q),

and the explicit constraints follow (Kumar et al. 2020, "a modular approach"):

    G = [I; -K_u^-1 K_y]   (rows reordered to q),    g = [0; K_u^-1 k(q, G yd)],

so that qd = G yd and qdd = G ydd + g. phi, K and k are CasADi SX functions of the
submechanism's joints; Newton steps and solves are MX expressions using CasADi's sparse QR,
so that the generated C code factorises K_u numerically instead of unrolling it.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from solver.hybrid.loop_kinematics import constraints
from solver.hybrid.spanning_tree import Submechanism

LINEAR_SOLVER = "qr"


@dataclass(frozen=True)
class ExplicitConstraints:
    """Explicit constraints at one configuration, local joint order: G (n x m), g, qd, qdd."""

    G: ca.MX
    g: ca.MX
    qd: ca.MX
    qdd: ca.MX


class LoopClosure:
    """Implicit constraints of one submechanism and their Newton / explicit resolution.

    ``fixed`` names the joints held fixed (the independent joints for q = gamma(y), the
    actuated joints for forward kinematics); the others (u) are solved for. ``role`` names
    the generated functions (``inverse`` or ``forward``).
    """

    def __init__(self, sub: Submechanism, fixed: tuple[str, ...], role: str = "inverse"):
        names = sub.joint_names
        self.sub = sub
        self.n = len(names)
        self.fixed = tuple(names.index(name) for name in fixed)
        self.free = tuple(i for i in range(self.n) if i not in self.fixed)
        order = self.fixed + self.free
        self.to_local = [order.index(i) for i in range(self.n)]  # (y, u) -> q
        q, qd = ca.SX.sym("q", self.n), ca.SX.sym("qd", self.n)
        phi = constraints(sub, q)
        if phi.numel() != len(self.free):
            raise ValueError(
                f"{sub.name}: {phi.numel()} constraints for {len(self.free)} "
                "dependent joints; the loop closure would not be square"
            )
        K = ca.jacobian(phi, q)
        k = -ca.jtimes(ca.jtimes(phi, q, qd), q, qd)  # -Kd qd = -(d2phi/dq2 qd) qd
        self.role = role
        tag = f"{sub.name}_{role}"
        self.phi = ca.Function(f"{tag}_phi", [q], [phi])
        self.K = ca.Function(f"{tag}_K", [q], [K])
        self.k = ca.Function(f"{tag}_k", [q, qd], [k])
        self.split_K = ca.Function(
            f"{tag}_KuKy", [q], [K[:, list(self.free)], K[:, list(self.fixed)]]
        )

    def kernels(self) -> tuple[ca.Function, ca.Function]:
        """SX kernels of the compiled cycle: ``phiK(q) -> phi, K_u, K_y`` (dense, columns in
        free and fixed order) and ``k(q, qd) -> k``, local joint order."""
        q, qd = ca.SX.sym("q", self.n), ca.SX.sym("qd", self.n)
        K_u, K_y = self.split_K(q)
        tag = f"{self.sub.name}_{self.role}"
        phi_K = ca.Function(f"{tag}_phiK", [q], [self.phi(q), ca.densify(K_u), ca.densify(K_y)])
        return phi_K, ca.Function(f"{tag}_kk", [q, qd], [ca.densify(self.k(q, qd))])

    def join(self, y: ca.MX, u: ca.MX) -> ca.MX:
        """Local joint vector q from the fixed part y and the dependent part u."""
        return ca.vertcat(y, u)[self.to_local]

    def newton_step(self, y: ca.MX, u: ca.MX, max_step: float | None = None) -> ca.MX:
        """u after one Newton step, u - K_u^-1 phi(q).

        ``max_step`` (m or rad) scales the step down so that no joint moves farther: far
        from the solution (a poor guess) Newton then creeps instead of diverging.
        """
        q = self.join(y, u)
        K_u, _ = self.split_K(q)
        step = ca.solve(K_u, self.phi(q), LINEAR_SOLVER)
        if max_step is not None:
            step = step * ca.fmin(1.0, max_step / ca.fmax(ca.norm_inf(step), 1e-300))
        return u - step

    def residual(self, y: ca.MX, u: ca.MX) -> ca.MX:
        """||phi(q)||_2 in m."""
        return ca.norm_2(self.phi(self.join(y, u)))

    def explicit(self, y: ca.MX, u: ca.MX, yd: ca.MX, ydd: ca.MX) -> ExplicitConstraints:
        """G, g, qd = G yd and qdd = G ydd + g at a closed configuration (paper eq. 1-3)."""
        q = self.join(y, u)
        K_u, K_y = self.split_K(q)
        m = len(self.fixed)
        G = ca.vertcat(ca.MX.eye(m), -ca.solve(K_u, K_y, LINEAR_SOLVER))[self.to_local, :]
        qd = G @ yd
        g_u = ca.solve(K_u, self.k(q, qd), LINEAR_SOLVER)
        g = ca.vertcat(ca.MX.zeros(m), g_u)[self.to_local]
        return ExplicitConstraints(G, g, qd, G @ ydd + g)
