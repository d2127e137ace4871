"""The kinematic tree read from a `pinocchio.Model`: joints, frames, inertias, DoF parents."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np
import pinocchio as pin

from solver.symbolic.errors import UnknownFrameError, UnsupportedJointError
from solver.symbolic.spatial import Matrix, Placement, skew

JointKind = Literal["free_flyer", "revolute", "prismatic"]

# Pinocchio joint type -> (kind, fixed axis or None when the axis is read from the joint).
_SUPPORTED: dict[str, tuple[JointKind, tuple[float, float, float] | None]] = {
    "JointModelFreeFlyer": ("free_flyer", None),
    "JointModelRX": ("revolute", (1.0, 0.0, 0.0)),
    "JointModelRY": ("revolute", (0.0, 1.0, 0.0)),
    "JointModelRZ": ("revolute", (0.0, 0.0, 1.0)),
    "JointModelRevoluteUnaligned": ("revolute", None),
    "JointModelPX": ("prismatic", (1.0, 0.0, 0.0)),
    "JointModelPY": ("prismatic", (0.0, 1.0, 0.0)),
    "JointModelPZ": ("prismatic", (0.0, 0.0, 1.0)),
    "JointModelPrismaticUnaligned": ("prismatic", None),
}
SUPPORTED_JOINT_TYPES: tuple[str, ...] = tuple(_SUPPORTED)


def quaternion_to_rotation(quat: Matrix) -> Matrix:
    """Rotation matrix of a quaternion stored ``(x, y, z, w)``, as Eigen (no normalisation)."""
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        ca.horzcat(2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        ca.horzcat(2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )


def axis_rotation(axis: np.ndarray, angle: Matrix) -> Matrix:
    """Rodrigues' formula ``I + sin(t) [u]_x + (1 - cos(t)) [u]_x^2`` for a unit axis ``u``."""
    ux = skew(ca.DM(axis))
    return ca.DM.eye(3) + ca.sin(angle) * ux + (1 - ca.cos(angle)) * ca.mtimes(ux, ux)


@dataclass(frozen=True)
class Joint:
    """One joint of the tree with the body it carries.

    ``placement`` is the joint frame in its parent joint frame at q = neutral; ``axis`` is the
    unit axis (joint frame) of a revolute or prismatic joint; the body inertia is ``mass``
    [kg], ``com`` [m] and ``inertia_com`` [kg m^2] about the centre of mass, in the joint frame.
    """

    id: int
    name: str
    kind: JointKind
    parent: int
    placement: Placement
    axis: np.ndarray | None
    idx_q: int
    nq: int
    idx_v: int
    nv: int
    mass: float
    com: np.ndarray
    inertia_com: np.ndarray

    def motion(self, q_joint: Matrix) -> Placement:
        """Placement of the joint's child frame in its parent frame, ``jM(q)``."""
        if self.kind == "free_flyer":
            return Placement(quaternion_to_rotation(q_joint[3:7]), q_joint[0:3])
        if self.kind == "revolute":
            return Placement(axis_rotation(self.axis, q_joint[0]), ca.DM.zeros(3, 1))
        return Placement(ca.DM.eye(3), ca.DM(self.axis) * q_joint[0])

    def motion_subspace(self) -> ca.DM:
        """Constant motion subspace ``S`` (6 x nv) in the joint frame, motions ``[v; w]``."""
        if self.kind == "free_flyer":
            return ca.DM.eye(6)
        column = np.zeros(6)
        offset = 3 if self.kind == "revolute" else 0
        column[offset : offset + 3] = self.axis
        return ca.DM(column)


@dataclass(frozen=True)
class Frame:
    """An operational frame: fixed ``placement`` in the frame of joint ``parent``."""

    id: int
    name: str
    parent: int
    placement: Placement


@dataclass(frozen=True)
class KinematicTree:
    """Everything our algorithms need from a `pinocchio.Model`, validated once.

    ``joints[0]`` is the universe (``None``); ``dof_parent[k]`` is the DoF that precedes DoF
    ``k`` on the path to the root (-1 at the root), Featherstone's lambda for the tree-sparse
    factorisation of the mass matrix. ``gravity`` is the spatial gravity ``[g; 0]`` in [m/s^2];
    ``armature`` (nv) [kg or kg m^2] is added to the diagonal of M, as Pinocchio's
    ``model.armature`` (the drives' reflected inertia: :mod:`solver.model.drives`).
    """

    joints: tuple[Joint | None, ...]
    frames: tuple[Frame, ...]
    nq: int
    nv: int
    gravity: np.ndarray
    dof_parent: tuple[int, ...]
    armature: np.ndarray

    @property
    def njoints(self) -> int:
        """Number of joints including the universe, as ``pin.Model.njoints``."""
        return len(self.joints)

    def moving_joints(self) -> tuple[Joint, ...]:
        """All joints except the universe, in Pinocchio's (parent-before-child) order."""
        return tuple(j for j in self.joints if j is not None)

    def support(self, joint_id: int) -> tuple[int, ...]:
        """Joint ids from the root to ``joint_id`` (universe excluded)."""
        path = []
        while joint_id > 0:
            path.append(joint_id)
            joint_id = self.joints[joint_id].parent
        return tuple(reversed(path))

    def frame(self, name: str) -> Frame:
        """The frame called ``name``; raises `UnknownFrameError`."""
        for frame in self.frames:
            if frame.name == name:
                return frame
        raise UnknownFrameError(name, tuple(f.name for f in self.frames))

    def total_mass(self) -> float:
        """Sum of the body masses in [kg] (the universe's inertia excluded, as Pinocchio)."""
        return float(sum(j.mass for j in self.moving_joints()))


def _read_joint(model: pin.Model, joint_id: int) -> Joint:
    joint_model = model.joints[joint_id]
    joint_type = joint_model.shortname()
    name = model.names[joint_id]
    if joint_type not in _SUPPORTED:
        raise UnsupportedJointError(joint_id, name, joint_type, SUPPORTED_JOINT_TYPES)
    kind, fixed_axis = _SUPPORTED[joint_type]
    axis = None
    if kind != "free_flyer":
        raw = fixed_axis if fixed_axis is not None else joint_model.extract().axis
        axis = np.asarray(raw, dtype=float) / np.linalg.norm(raw)
    inertia = model.inertias[joint_id]
    return Joint(
        id=joint_id,
        name=name,
        kind=kind,
        parent=int(model.parents[joint_id]),
        placement=Placement.from_pinocchio(model.jointPlacements[joint_id]),
        axis=axis,
        idx_q=joint_model.idx_q,
        nq=joint_model.nq,
        idx_v=joint_model.idx_v,
        nv=joint_model.nv,
        mass=float(inertia.mass),
        com=np.array(inertia.lever),
        inertia_com=np.array(inertia.inertia),
    )


def _dof_parents(joints: tuple[Joint | None, ...], nv: int) -> tuple[int, ...]:
    parents = [-1] * nv
    for joint in joints[1:]:
        parent = joints[joint.parent]
        parents[joint.idx_v] = -1 if parent is None else parent.idx_v + parent.nv - 1
        for k in range(1, joint.nv):
            parents[joint.idx_v + k] = joint.idx_v + k - 1
    return tuple(parents)


def read_tree(model: pin.Model) -> KinematicTree:
    """Validate ``model`` and extract its kinematic tree; raises `UnsupportedJointError`."""
    joints: tuple[Joint | None, ...] = (
        None,
        *(_read_joint(model, i) for i in range(1, model.njoints)),
    )
    frames = tuple(
        Frame(i, f.name, int(f.parentJoint), Placement.from_pinocchio(f.placement))
        for i, f in enumerate(model.frames)
    )
    return KinematicTree(
        joints=joints,
        frames=frames,
        nq=model.nq,
        nv=model.nv,
        gravity=np.array(model.gravity.vector),
        dof_parent=_dof_parents(joints, model.nv),
        armature=np.array(model.armature, dtype=float),
    )
