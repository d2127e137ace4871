"""Forward kinematics in the world frame: placements, velocities, accelerations, Jacobians, CoM.

Every recursion runs in the world frame (as Pinocchio's Jacobian and CRBA do): joint ``i``
has world placement ``oMi = oMparent * placement * jM(q_i)``, world motion subspace
``S_i = oMi . S_local``, spatial velocity ``v_i = v_parent + S_i qd_i`` and spatial
acceleration ``a_i = a_parent + S_i qdd_i + v_i × S_i qd_i`` (RBDA eq. 2.38, since
``d/dt S_i = v_i × S_i``). Motions are ``[v; w]`` about the world origin.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import pinocchio as pin

from solver.symbolic.errors import UnknownReferenceFrameError
from solver.symbolic.joints import Frame, KinematicTree, read_tree
from solver.symbolic.spatial import Matrix, Placement, cross_motion


@dataclass(frozen=True)
class KinematicState:
    """World-frame kinematics of every joint (index 0 is the universe).

    ``oMi`` placements, ``S`` motion subspaces (6 x nv_i, zero-width for the universe),
    ``v`` spatial velocities [m/s, rad/s], ``a`` spatial accelerations without gravity
    [m/s^2, rad/s^2]; ``v``/``a`` are ``None`` when not requested. ``qdd`` is the joint-space
    acceleration the state was built from (nv; ``None`` without ``a``), for the armature.
    """

    oMi: tuple[Placement, ...]  # noqa: N815 (Pinocchio's name)
    S: tuple[Matrix, ...]
    v: tuple[Matrix, ...] | None
    a: tuple[Matrix, ...] | None
    qdd: Matrix | None = None
    # Frame placements already built from this state, reused so that SX expressions share
    # them instead of repeating the product for every Jacobian column.
    frame_placements: dict[int, Placement] = field(default_factory=dict, compare=False)


def forward_kinematics(
    tree: KinematicTree, q: Matrix, v: Matrix | None = None, a: Matrix | None = None
) -> KinematicState:
    """World-frame placements (and velocities, accelerations) of all joints, as
    ``pin.forwardKinematics(model, data, q[, v[, a]])``."""
    identity = Placement(ca.DM.eye(3), ca.DM.zeros(3, 1))
    oMi, S = [identity], [ca.DM.zeros(6, 0)]
    vel = [ca.DM.zeros(6, 1)] if v is not None else None
    acc = [ca.DM.zeros(6, 1)] if a is not None else None
    for joint in tree.moving_joints():
        q_j = q[joint.idx_q : joint.idx_q + joint.nq]
        placement = oMi[joint.parent].compose(joint.placement).compose(joint.motion(q_j))
        S_local = joint.motion_subspace()
        S_world = ca.horzcat(*(placement.act_motion(S_local[:, k]) for k in range(joint.nv)))
        oMi.append(placement)
        S.append(S_world)
        if vel is None:
            continue
        v_joint = ca.mtimes(S_world, v[joint.idx_v : joint.idx_v + joint.nv])
        vel.append(vel[joint.parent] + v_joint)
        if acc is not None:
            a_joint = ca.mtimes(S_world, a[joint.idx_v : joint.idx_v + joint.nv])
            acc.append(acc[joint.parent] + a_joint + cross_motion(vel[-1], v_joint))
    return KinematicState(
        tuple(oMi),
        tuple(S),
        None if vel is None else tuple(vel),
        None if acc is None else tuple(acc),
        None if acc is None else a,
    )


def frame_placement(state: KinematicState, frame: Frame) -> Placement:
    """World placement ``oMf = oMi * iMf`` of a frame, as ``pin.updateFramePlacements``."""
    if frame.id not in state.frame_placements:
        state.frame_placements[frame.id] = state.oMi[frame.parent].compose(frame.placement)
    return state.frame_placements[frame.id]


def express_motion(
    state: KinematicState, frame: Frame, motion_world: Matrix, reference: pin.ReferenceFrame
) -> Matrix:
    """Express a world motion (about the world origin) of the frame's body in ``reference``.

    LOCAL: frame axes and origin; WORLD: unchanged; LOCAL_WORLD_ALIGNED: world axes,
    frame origin (``lin + w × p_f``).
    """
    if reference == pin.LOCAL:
        return frame_placement(state, frame).act_inv_motion(motion_world)
    if reference == pin.WORLD:
        return motion_world
    if reference == pin.LOCAL_WORLD_ALIGNED:
        p = frame_placement(state, frame).p
        w = motion_world[3:6]
        return ca.vertcat(motion_world[0:3] + ca.cross(w, p), w)
    raise UnknownReferenceFrameError(reference)


def frame_velocity(state: KinematicState, frame: Frame, reference: pin.ReferenceFrame) -> Matrix:
    """Spatial velocity ``[v; w]`` [m/s, rad/s] of a frame, as ``pin.getFrameVelocity``."""
    return express_motion(state, frame, state.v[frame.parent], reference)


def frame_acceleration(
    state: KinematicState, frame: Frame, reference: pin.ReferenceFrame
) -> Matrix:
    """Spatial acceleration [m/s^2, rad/s^2] of a frame, as ``pin.getFrameAcceleration``."""
    return express_motion(state, frame, state.a[frame.parent], reference)


def frame_classical_acceleration(
    state: KinematicState, frame: Frame, reference: pin.ReferenceFrame
) -> Matrix:
    """Classical acceleration ``[a + w × v; alpha]``, as ``pin.getFrameClassicalAcceleration``."""
    vel = frame_velocity(state, frame, reference)
    acc = frame_acceleration(state, frame, reference)
    return ca.vertcat(acc[0:3] + ca.cross(vel[3:6], vel[0:3]), acc[3:6])


def frame_jacobian(
    tree: KinematicTree, state: KinematicState, frame: Frame, reference: pin.ReferenceFrame
) -> Matrix:
    """Frame Jacobian (6 x nv) with ``J v = frame_velocity``, as ``pin.computeFrameJacobian``."""
    support = set(tree.support(frame.parent))
    columns = []
    for joint in tree.moving_joints():
        if joint.id in support:
            columns.extend(
                express_motion(state, frame, state.S[joint.id][:, k], reference)
                for k in range(joint.nv)
            )
        else:
            columns.append(ca.DM.zeros(6, joint.nv))
    return ca.horzcat(*columns)


def center_of_mass(
    tree: KinematicTree, state: KinematicState
) -> tuple[Matrix, Matrix | None, Matrix | None]:
    """World CoM position [m], velocity [m/s] and classical acceleration [m/s^2], as
    ``pin.centerOfMass(model, data, q[, v[, a]])`` (``None`` for what ``state`` lacks).

    Each body contributes ``m c``, ``m (v + w × c)`` and ``m (a + alpha × c + w × cdot)`` with
    ``c`` its world CoM and ``[v; w]``, ``[a; alpha]`` its world spatial motion.
    """
    total = tree.total_mass()
    com, vcom, acom = ca.DM.zeros(3, 1), ca.DM.zeros(3, 1), ca.DM.zeros(3, 1)
    for joint in tree.moving_joints():
        c = state.oMi[joint.id].act_point(ca.DM(joint.com))
        com += joint.mass * c
        if state.v is None:
            continue
        v = state.v[joint.id]
        c_dot = v[0:3] + ca.cross(v[3:6], c)
        vcom += joint.mass * c_dot
        if state.a is not None:
            a = state.a[joint.id]
            acom += joint.mass * (a[0:3] + ca.cross(a[3:6], c) + ca.cross(v[3:6], c_dot))
    return (
        com / total,
        None if state.v is None else vcom / total,
        None if state.a is None else acom / total,
    )


def homogeneous(placement: Placement) -> Matrix:
    """4x4 homogeneous matrix ``[[R, p], [0, 1]]`` of a placement, as ``pin.SE3.homogeneous``."""
    return ca.vertcat(ca.horzcat(placement.R, placement.p), ca.DM([[0, 0, 0, 1]]))


def _frame_of(tree: KinematicTree, frame: str | int) -> Frame:
    return tree.frames[frame] if isinstance(frame, int) else tree.frame(frame)


def joint_placements_function(model: pin.Model, symbol: type = ca.SX) -> ca.Function:
    """``joint_placements(q) -> oMi`` : one 4x4 homogeneous output per joint (universe first),
    as ``pin.forwardKinematics`` then ``data.oMi[i].homogeneous``."""
    tree = read_tree(model)
    q = symbol.sym("q", tree.nq)
    state = forward_kinematics(tree, q)
    names = ["universe", *(j.name for j in tree.moving_joints())]
    outputs = [homogeneous(m) for m in state.oMi]
    return ca.Function("joint_placements", [q], outputs, ["q"], [f"oMi_{n}" for n in names])


def frame_placements_function(model: pin.Model, symbol: type = ca.SX) -> ca.Function:
    """``frame_placements(q) -> oMf`` : one 4x4 homogeneous output per frame, in frame-id
    order, as ``pin.updateFramePlacements`` then ``data.oMf[i].homogeneous``."""
    tree = read_tree(model)
    q = symbol.sym("q", tree.nq)
    state = forward_kinematics(tree, q)
    outputs = [homogeneous(frame_placement(state, f)) for f in tree.frames]
    names = [f"oMf_{f.id}" for f in tree.frames]
    return ca.Function("frame_placements", [q], outputs, ["q"], names)


def frame_placement_function(
    model: pin.Model, frame: str | int, symbol: type = ca.SX
) -> ca.Function:
    """``frame_placement(q) -> (R, p)``: world rotation (3x3) and position [m] of one frame."""
    tree = read_tree(model)
    q = symbol.sym("q", tree.nq)
    placement = frame_placement(forward_kinematics(tree, q), _frame_of(tree, frame))
    return ca.Function("frame_placement", [q], [placement.R, placement.p], ["q"], ["R", "p"])


def frame_velocity_function(
    model: pin.Model, frame: str | int, reference: pin.ReferenceFrame, symbol: type = ca.SX
) -> ca.Function:
    """``frame_velocity(q, v) -> [v; w]`` [m/s, rad/s] as ``pin.getFrameVelocity``."""
    tree = read_tree(model)
    f = _frame_of(tree, frame)
    q, v = symbol.sym("q", tree.nq), symbol.sym("v", tree.nv)
    out = frame_velocity(forward_kinematics(tree, q, v), f, reference)
    return ca.Function("frame_velocity", [q, v], [out], ["q", "v"], ["velocity"])


def frame_acceleration_function(
    model: pin.Model,
    frame: str | int,
    reference: pin.ReferenceFrame,
    classical: bool = False,
    symbol: type = ca.SX,
) -> ca.Function:
    """``frame_acceleration(q, v, a) -> [a; alpha]`` [m/s^2, rad/s^2] as
    ``pin.getFrameAcceleration`` (spatial) or, with ``classical``,
    ``pin.getFrameClassicalAcceleration``."""
    tree = read_tree(model)
    f = _frame_of(tree, frame)
    q, v, a = symbol.sym("q", tree.nq), symbol.sym("v", tree.nv), symbol.sym("a", tree.nv)
    state = forward_kinematics(tree, q, v, a)
    if classical:
        out = frame_classical_acceleration(state, f, reference)
    else:
        out = frame_acceleration(state, f, reference)
    return ca.Function("frame_acceleration", [q, v, a], [out], ["q", "v", "a"], ["acceleration"])


def frame_jacobian_function(
    model: pin.Model, frame: str | int, reference: pin.ReferenceFrame, symbol: type = ca.SX
) -> ca.Function:
    """``frame_jacobian(q) -> J`` (6 x nv) as ``pin.computeFrameJacobian``."""
    tree = read_tree(model)
    f = _frame_of(tree, frame)
    q = symbol.sym("q", tree.nq)
    J = frame_jacobian(tree, forward_kinematics(tree, q), f, reference)
    return ca.Function("frame_jacobian", [q], [J], ["q"], ["J"])


def center_of_mass_function(model: pin.Model, symbol: type = ca.SX) -> ca.Function:
    """``center_of_mass(q, v, a) -> (com, vcom, acom)`` [m, m/s, m/s^2] as ``pin.centerOfMass``."""
    tree = read_tree(model)
    q, v, a = symbol.sym("q", tree.nq), symbol.sym("v", tree.nv), symbol.sym("a", tree.nv)
    outputs = list(center_of_mass(tree, forward_kinematics(tree, q, v, a)))
    return ca.Function(
        "center_of_mass", [q, v, a], outputs, ["q", "v", "a"], ["com", "vcom", "acom"]
    )


def total_mass(model: pin.Model) -> float:
    """Total mass [kg] of the model, as ``pin.computeTotalMass``."""
    return read_tree(model).total_mass()


__all__ = [
    "KinematicState",
    "center_of_mass",
    "center_of_mass_function",
    "express_motion",
    "forward_kinematics",
    "frame_acceleration",
    "frame_acceleration_function",
    "frame_classical_acceleration",
    "frame_jacobian",
    "frame_jacobian_function",
    "frame_placement",
    "frame_placement_function",
    "frame_placements_function",
    "frame_velocity",
    "frame_velocity_function",
    "homogeneous",
    "joint_placements_function",
    "total_mass",
]
