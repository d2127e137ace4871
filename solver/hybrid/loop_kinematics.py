"""Symbolic (CasADi) kinematics of one submechanism, relative to its root body.

Implements the implicit constraints phi(q) = 0 of paper Table I: for every cut joint the
difference of the positions of its two frames, in the submechanism's root frame.
"""

from __future__ import annotations

import casadi as ca

from solver.hybrid.spanning_tree import Submechanism


def rotate(axis: tuple[float, float, float], angle: ca.SX, v: list[ca.SX]) -> list[ca.SX]:
    """``v`` rotated about a constant unit ``axis`` by ``angle`` rad (Rodrigues, on a vector)."""
    a = [float(x) for x in axis]
    c, s = ca.cos(angle), ca.sin(angle)
    cross = [a[1] * v[2] - a[2] * v[1], a[2] * v[0] - a[0] * v[2], a[0] * v[1] - a[1] * v[0]]
    along = (1.0 - c) * (a[0] * v[0] + a[1] * v[1] + a[2] * v[2])
    return [c * v[i] + s * cross[i] + along * a[i] for i in range(3)]


def frame_positions(sub: Submechanism, q: ca.SX) -> dict[str, ca.SX]:
    """Root-frame positions (m) of the submechanism's cut-joint frames.

    Evaluated leaf to root as nested vector rotations, p = o_1 + R_1 (o_2 + R_2 (... + f)),
    which is several times cheaper (and so are its derivatives) than composing matrices.
    """
    by_child = {joint.child: (index, joint) for index, joint in enumerate(sub.joints)}
    out = {}
    for frame in sub.frames:
        v = [ca.SX(float(x)) for x in frame.offset_m]
        body = frame.body
        while body != sub.root:
            index, joint = by_child[body]
            if joint.kind == "revolute":
                v = rotate(joint.axis, q[index], v)
            else:
                v = [v[i] + joint.axis[i] * q[index] for i in range(3)]
            v = [v[i] + joint.origin_m[i] for i in range(3)]
            body = joint.parent
        out[frame.name] = ca.vertcat(*v)
    return out


def constraints(sub: Submechanism, q: ca.SX) -> ca.SX:
    """phi(q): stacked cut-joint position errors in m (3 per spherical, 2 per planar cut)."""
    positions = frame_positions(sub, q)
    parts = []
    for cut in sub.cuts:
        error = positions[cut.frame_a] - positions[cut.frame_b]
        if cut.kind == "spherical":
            parts.append(error)
        else:
            parts.append(ca.vertcat(*(ca.dot(ca.DM(axis), error) for axis in cut.plane)))
    return ca.vertcat(*parts)
