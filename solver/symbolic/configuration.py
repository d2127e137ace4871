"""The configuration manifold: integrate, difference and neutral, as Pinocchio.

A free flyer stores ``q = [p; quat]`` with ``quat = (x, y, z, w)`` and moves with the
velocity ``[v; w]`` expressed in its local frame; ``integrate`` is ``M(q) * exp6(v)`` and
``difference`` is ``log6(M(q0)^{-1} M(q1))``, both on SE(3), exactly as
``pin.integrate`` / ``pin.difference``. Revolute and prismatic joints are Euclidean.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin

from solver.symbolic.joints import Joint, KinematicTree, quaternion_to_rotation, read_tree
from solver.symbolic.spatial import Matrix

# Below this angle [rad] the closed forms are replaced by their Taylor series; the series
# used are exact to double precision there (error ~ t^4 / 720 < 1e-17), as Pinocchio does.
_TAYLOR_ANGLE = 1e-4


def _safe(t2: Matrix) -> Matrix:
    """``t2`` where it is large, 1 elsewhere: keeps the unused branch of `if_else` finite."""
    return ca.if_else(t2 < _TAYLOR_ANGLE**2, 1.0, t2)


def exp3_left_jacobian_terms(w: Matrix) -> tuple[Matrix, Matrix, Matrix]:
    """Coefficients of ``V(w) = a I + b w w^T + c [w]_x`` in ``exp6``'s translation.

    ``a = sin t / t``, ``b = (1 - a) / t^2``, ``c = (1 - cos t) / t^2`` with ``t = |w|``.
    """
    t2 = ca.dot(w, w)
    small = t2 < _TAYLOR_ANGLE**2
    ts2 = _safe(t2)
    ts = ca.sqrt(ts2)
    a = ca.if_else(small, 1 - t2 / 6, ca.sin(ts) / ts)
    b = ca.if_else(small, 1.0 / 6 - t2 / 120, (1 - ca.sin(ts) / ts) / ts2)
    c = ca.if_else(small, 0.5 - t2 / 24, (1 - ca.cos(ts)) / ts2)
    return a, b, c


def quaternion_exp(w: Matrix) -> Matrix:
    """Unit quaternion ``(x, y, z, w)`` of the rotation ``exp3(w)``, ``w`` in [rad]."""
    t2 = ca.dot(w, w)
    small = t2 < _TAYLOR_ANGLE**2
    ts = ca.sqrt(_safe(t2))
    half_sinc = ca.if_else(small, 0.5 - t2 / 48, ca.sin(ts / 2) / ts)
    return ca.vertcat(half_sinc * w, ca.if_else(small, 1 - t2 / 8, ca.cos(ts / 2)))


def quaternion_product(a: Matrix, b: Matrix) -> Matrix:
    """Hamilton product ``a ⊗ b`` of quaternions stored ``(x, y, z, w)``."""
    av, aw, bv, bw = a[0:3], a[3], b[0:3], b[3]
    return ca.vertcat(aw * bv + bw * av + ca.cross(av, bv), aw * bw - ca.dot(av, bv))


def quaternion_log(quat: Matrix) -> Matrix:
    """Rotation vector [rad] of a unit quaternion ``(x, y, z, w)``, angle in ``[0, pi]``."""
    sign = ca.if_else(quat[3] < 0, -1.0, 1.0)
    vec, w = sign * quat[0:3], sign * quat[3]
    n2 = ca.dot(vec, vec)
    small = n2 < _TAYLOR_ANGLE**2
    n = ca.sqrt(_safe(n2))
    # 2 atan2(n, w) / n, with its series 2 / w (1 - n^2 / (3 w^2)) near n = 0.
    scale = ca.if_else(small, 2 / w * (1 - n2 / (3 * w * w)), 2 * ca.atan2(n, w) / n)
    return scale * vec


def log6_translation(w: Matrix, p: Matrix) -> Matrix:
    """Linear part of ``log6``: ``V(w)^{-1} p = alpha p - 1/2 w × p + beta (w . p) w``."""
    t2 = ca.dot(w, w)
    small = t2 < _TAYLOR_ANGLE**2
    ts2 = _safe(t2)
    ts = ca.sqrt(ts2)
    st, ct = ca.sin(ts), ca.cos(ts)
    alpha = ca.if_else(small, 1 - t2 / 12 - t2 * t2 / 720, ts * st / (2 * (1 - ct)))
    beta = ca.if_else(small, 1.0 / 12 + t2 / 720, 1 / ts2 - st / (2 * ts * (1 - ct)))
    return alpha * p - 0.5 * ca.cross(w, p) + beta * ca.dot(w, p) * w


def rotation_log(R: Matrix) -> Matrix:
    """Rotation vector [rad] of a rotation matrix, as ``pin.log3`` for angles below ``pi``.

    ``w = atan2(s, c) / (2 s) vee(R - R^T)`` with ``s = sin t = |vee| / 2``,
    ``c = cos t = (tr R - 1) / 2``; its series ``(1 + s^2 / 6) / 2`` near ``t = 0`` keeps the
    expression and its derivatives finite at the identity. Ill-conditioned near ``t = pi``.
    """
    vee = ca.vertcat(R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1])
    s2 = ca.dot(vee, vee) / 4
    c = (R[0, 0] + R[1, 1] + R[2, 2] - 1) / 2
    small = ca.logic_and(s2 < _TAYLOR_ANGLE**2, c > 0)
    s = ca.sqrt(ca.if_else(small, 1.0, s2))
    scale = ca.if_else(small, (1 + s2 / 6) / 2, ca.atan2(s, c) / (2 * s))
    return scale * vee


def placement_log(R: Matrix, p: Matrix) -> Matrix:
    """Twist ``[v; w]`` with ``exp6([v; w]) = (R, p)``, as ``pin.log6`` for angles below ``pi``."""
    w = rotation_log(R)
    return ca.vertcat(log6_translation(w, p), w)


def _free_flyer_integrate(q: Matrix, v: Matrix) -> Matrix:
    w = v[3:6]
    a, b, c = exp3_left_jacobian_terms(w)
    dp = a * v[0:3] + b * ca.dot(w, v[0:3]) * w + c * ca.cross(w, v[0:3])
    quat0 = q[3:7]
    quat = quaternion_product(quat0, quaternion_exp(w))
    # Pinocchio keeps the result in the hemisphere of quat0, then renormalises to first order.
    quat = ca.if_else(ca.dot(quat, quat0) < 0, -quat, quat)
    quat = quat * (3 - ca.dot(quat, quat)) / 2
    return ca.vertcat(q[0:3] + ca.mtimes(quaternion_to_rotation(quat0), dp), quat)


def _free_flyer_difference(q0: Matrix, q1: Matrix) -> Matrix:
    quat0 = q0[3:7]
    conj0 = ca.vertcat(-quat0[0:3], quat0[3])
    p = ca.mtimes(quaternion_to_rotation(quat0).T, q1[0:3] - q0[0:3])
    w = quaternion_log(quaternion_product(conj0, q1[3:7]))
    return ca.vertcat(log6_translation(w, p), w)


def _joint_slices(joint: Joint) -> tuple[slice, slice]:
    return slice(joint.idx_q, joint.idx_q + joint.nq), slice(joint.idx_v, joint.idx_v + joint.nv)


def integrate(tree: KinematicTree, q: Matrix, v: Matrix) -> Matrix:
    """Expression of ``q ⊕ v``: the configuration reached from ``q`` at velocity ``v`` in 1 s."""
    parts = []
    for joint in tree.moving_joints():
        sq, sv = _joint_slices(joint)
        if joint.kind == "free_flyer":
            parts.append(_free_flyer_integrate(q[sq], v[sv]))
        else:
            parts.append(q[sq] + v[sv])
    return ca.vertcat(*parts)


def difference(tree: KinematicTree, q0: Matrix, q1: Matrix) -> Matrix:
    """Expression of ``q1 ⊖ q0``: the velocity that integrates ``q0`` into ``q1`` in 1 s."""
    parts = []
    for joint in tree.moving_joints():
        sq, _ = _joint_slices(joint)
        if joint.kind == "free_flyer":
            parts.append(_free_flyer_difference(q0[sq], q1[sq]))
        else:
            parts.append(q1[sq] - q0[sq])
    return ca.vertcat(*parts)


def neutral_configuration(model: pin.Model) -> np.ndarray:
    """Neutral configuration (zeros, identity quaternion ``(0, 0, 0, 1)``), as ``pin.neutral``."""
    tree = read_tree(model)
    q = np.zeros(tree.nq)
    for joint in tree.moving_joints():
        if joint.kind == "free_flyer":
            q[joint.idx_q + 6] = 1.0
    return q


def integrate_function(model: pin.Model, symbol: type = ca.SX) -> ca.Function:
    """``integrate(q, v) -> q_next`` as ``pin.integrate(model, q, v)``."""
    tree = read_tree(model)
    q, v = symbol.sym("q", tree.nq), symbol.sym("v", tree.nv)
    return ca.Function("integrate", [q, v], [integrate(tree, q, v)], ["q", "v"], ["q_next"])


def difference_function(model: pin.Model, symbol: type = ca.SX) -> ca.Function:
    """``difference(q0, q1) -> dq`` as ``pin.difference(model, q0, q1)``."""
    tree = read_tree(model)
    q0, q1 = symbol.sym("q0", tree.nq), symbol.sym("q1", tree.nq)
    return ca.Function("difference", [q0, q1], [difference(tree, q0, q1)], ["q0", "q1"], ["dq"])


__all__ = [
    "difference",
    "difference_function",
    "integrate",
    "integrate_function",
    "neutral_configuration",
    "placement_log",
    "quaternion_exp",
    "quaternion_log",
    "quaternion_product",
    "rotation_log",
]
