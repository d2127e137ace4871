"""The per-submechanism path the compiled cycle replaced, kept as a reference for the tests.

An MX graph of all seven resolutions whose linear solves are CasADi's sparse QR
(``resolve_cycle``, one Newton step per call), repeated from Python until every
submechanism's ||phi|| <= 1e-12 m, then Pinocchio's RNEA on the spanning tree and
u = P tau. This is the implementation of main before the compiled cycle (commit 31469d1),
independent of the C driver in every part but the SX constraint functions.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from solver.cache import cache_dir
from solver.hybrid import HybridModel
from solver.hybrid.compiled import load_or_rebuild
from solver.hybrid.hybrid_model import MAX_ITERATIONS, RESIDUAL_TOLERANCE_M, WARM_START_RADIUS
from solver.hybrid.loop_closure import LINEAR_SOLVER, LoopClosure
from solver.hybrid.spine_stewart import StewartGeometry, gamma_sx, layout, twist_jacobian_sx


def _spine_function(spine) -> ca.Function:
    y, yd, ydd = (ca.SX.sym(s, 6) for s in ("y", "yd", "ydd"))
    q = gamma_sx(spine, y)
    G = ca.jacobian(q, y)
    qd = G @ yd
    qdd = G @ ydd + ca.jtimes(qd, y, yd)
    J = twist_jacobian_sx(spine, y)
    return ca.Function("ref_spine_gamma", [y, yd, ydd], [q, qd, qdd, G, J, ca.det(J)])


def reference_function(hybrid: HybridModel) -> ca.Function:
    """``resolve_cycle`` as main built it (explicit_model.build_functions of 31469d1)."""
    tree, joint_order = hybrid.tree, hybrid.joint_names
    spine = layout(StewartGeometry(), hybrid.exo.description.dimensions.spine_origin_m)
    internal = [name for sub in tree.submechanisms for name in sub.joint_names]
    to_urdf = [internal.index(name) for name in joint_order]
    where = {name: i for i, name in enumerate(joint_order)}
    n = len(joint_order)
    y, yd, ydd = (ca.MX.sym(s, 20) for s in ("y", "yd", "ydd"))
    q_warm = ca.MX.sym("q_warm", n)
    y_warm, G_warm = ca.MX.sym("y_warm", 20), ca.MX.sym("G_warm", n, 20)
    predicted = q_warm + G_warm @ (y - y_warm)
    parts: dict[str, list] = {k: [] for k in ("q", "qd", "qdd", "res", "G", "act", "P", "mode")}
    spine_gamma = _spine_function(spine)
    y_start = 0
    for sub in tree.submechanisms:
        m = len(sub.independent)
        rows = slice(y_start, y_start + m)
        y_start += m
        y_l, yd_l, ydd_l = y[rows], yd[rows], ydd[rows]
        local = [where[name] for name in sub.joint_names]
        inverse = LoopClosure(sub, sub.independent, "reference")
        if sub.kind == "6UPS":
            q_l, qd_l, qdd_l, G_l, J, det_J = spine_gamma(y_l, yd_l, ydd_l)
            J_inverse = ca.solve(J, ca.MX.eye(6), LINEAR_SOLVER)
            parts["mode"] = [det_J, ca.norm_fro(J) * ca.norm_fro(J_inverse)]
        else:
            u = inverse.newton_step(y_l, predicted[local][list(inverse.free)])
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
        parts["P"].append(ca.solve(G_a.T, G_l.T, LINEAR_SOLVER))
    stack = lambda key: ca.densify(ca.vertcat(*parts[key])[to_urdf])  # noqa: E731
    return ca.Function(
        "reference_cycle",
        [y, yd, ydd, q_warm, y_warm, G_warm],
        [
            stack("q"),
            stack("qd"),
            stack("qdd"),
            ca.densify(ca.vertcat(*parts["res"])),
            ca.densify(ca.diagcat(*parts["G"])[to_urdf, :]),
            ca.densify(ca.vertcat(*parts["act"])),
            ca.densify(ca.diagcat(*parts["P"])[:, to_urdf]),
            ca.densify(ca.vertcat(*parts["mode"])),
        ],
        ["y", "yd", "ydd", "q_warm", "y_warm", "G_warm"],
        ["q", "qd", "qdd", "residual", "G", "act", "P", "spine_mode"],
    )


class ReferenceCycle:
    """Warm-started resolution + Pinocchio RNEA + u = P tau, as main computed them."""

    def __init__(self, hybrid: HybridModel):
        function = reference_function(hybrid)
        _, compiled = load_or_rebuild([function], cache_dir("hybrid-reference"))
        self.f = compiled["reference_cycle"]
        self.hybrid = hybrid
        self.data = hybrid.model.createData()
        self.q_design = hybrid.cycle.f["q_design"].copy()
        self.f.inputs["y_warm"][:] = np.inf

    def resolve(self, y: np.ndarray, yd: np.ndarray, ydd: np.ndarray) -> dict[str, np.ndarray]:
        """Outputs of the converged resolution (q, qd, qdd, G, P, act, spine_mode, ...)."""
        f, inputs = self.f, self.f.inputs
        if np.abs(y - inputs["y_warm"]).max() > WARM_START_RADIUS:
            inputs["G_warm"][:] = 0.0
            inputs["q_warm"][:] = self.q_design
            inputs["y_warm"][:] = y
        inputs["y"][:], inputs["yd"][:], inputs["ydd"][:] = y, yd, ydd
        f()
        for _ in range(MAX_ITERATIONS):
            if f.outputs["residual"].max() <= RESIDUAL_TOLERANCE_M:
                break
            inputs["q_warm"][:], inputs["y_warm"][:] = f.outputs["q"], y
            f()
        assert f.outputs["residual"].max() <= RESIDUAL_TOLERANCE_M
        inputs["q_warm"][:], inputs["y_warm"][:] = f.outputs["q"], y
        inputs["G_warm"][:] = f.outputs["G"]
        return {
            "q": f.outputs["q"].copy(),
            "qd": f.outputs["qd"].copy(),
            "qdd": f.outputs["qdd"].copy(),
            "G": f.matrix("G").copy(),
            "P": f.matrix("P").copy(),
            "act": f.outputs["act"].copy(),
            "spine_mode": f.outputs["spine_mode"].copy(),
        }

    def forces(
        self,
        y: np.ndarray,
        yd: np.ndarray,
        ydd: np.ndarray,
        base: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
        wrenches: dict[str, np.ndarray] | None = None,
    ) -> tuple[dict[str, np.ndarray], np.ndarray]:
        """The resolution and tau_q = pin.rnea(...) (base first) at (y, yd, ydd)."""
        out = self.resolve(y, yd, ydd)
        base_q, base_v, base_a = base or (
            np.array([0, 0, 0, 0, 0, 0, 1.0]),
            np.zeros(6),
            np.zeros(6),
        )
        model = self.hybrid.model
        q = np.concatenate([base_q, out["q"]])
        v = np.concatenate([base_v, out["qd"]])
        a = np.concatenate([base_a, out["qdd"]])
        fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            fext.append(pin.Force.Zero())
        for name, wrench in (wrenches or {}).items():
            frame = model.frames[model.getFrameId(name)]
            fext[frame.parentJoint] = fext[frame.parentJoint] + frame.placement.act(
                pin.Force(wrench)
            )
        return out, pin.rnea(model, self.data, q, v, a, fext).copy()
