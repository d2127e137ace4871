"""The spanning tree of the full hybrid model as data: bodies, joints, cut joints, URDF.

Every joint frame keeps the orientation of its parent body at zero joint value (no rpy), so a
body's axes are the pelvis axes when all tree joints are zero; axes may point anywhere
(Pinocchio builds revolute/prismatic "unaligned" joints for them). All lengths in m, masses
in kg, inertias in kg m^2 about the body's centre of mass.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal
from xml.etree import ElementTree as ET

import numpy as np
import pinocchio as pin

JointKind = Literal["revolute", "prismatic"]
CutKind = Literal["spherical", "planar_revolute"]
SubmechanismKind = Literal["6UPS", "knee_linkage", "3R2US"]


def vec(*values: float) -> tuple[float, float, float]:
    """A 3-vector as a hashable tuple of floats."""
    x, y, z = (float(v) for v in values)
    return (x, y, z)


@dataclass(frozen=True)
class Body:
    """A rigid body: mass in kg, CoM in m and inertia about the CoM in kg m^2 (body axes)."""

    name: str
    mass_kg: float = 0.0
    com_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia_kgm2: tuple[float, ...] = (0.0,) * 9

    @property
    def inertia(self) -> np.ndarray:
        """Rotational inertia about the CoM as a 3x3 array in kg m^2."""
        return np.array(self.inertia_kgm2).reshape(3, 3)


@dataclass(frozen=True)
class TreeJoint:
    """A one-DOF spanning-tree joint; ``origin_m`` in the parent frame, ``axis`` a unit vector.

    ``lower``/``upper`` bound the joint in m or rad (loose for passive joints).
    """

    name: str
    kind: JointKind
    parent: str
    child: str
    origin_m: tuple[float, float, float]
    axis: tuple[float, float, float]
    lower: float = -np.pi
    upper: float = np.pi


@dataclass(frozen=True)
class TreeFrame:
    """A massless frame fixed to ``body`` at ``offset_m`` (a cut-joint side or an op frame)."""

    name: str
    body: str
    offset_m: tuple[float, float, float]


@dataclass(frozen=True)
class CutJoint:
    """A cut joint: frames ``frame_a`` and ``frame_b`` must coincide.

    ``spherical``: 3D translation constraint (3 equations). ``planar_revolute``: a revolute
    joint of a planar loop, translation constraint along the two in-plane axes ``plane``
    (unit vectors in the submechanism's root frame), 2 equations.
    """

    frame_a: str
    frame_b: str
    kind: CutKind
    plane: tuple[tuple[float, float, float], ...] = ()

    @property
    def size(self) -> int:
        """Number of scalar constraints this cut joint imposes."""
        return 3 if self.kind == "spherical" else 2


@dataclass(frozen=True)
class Submechanism:
    """One closed-loop submechanism: its tree joints (parents first), cuts and joint roles.

    ``root`` is the body the submechanism hangs from; ``independent`` are the tree-abstraction
    joints it realises, ``actuated`` its actuated tree joints (in Table I order) and
    ``actuator_names`` the Table I names of those actuators.
    """

    name: str
    kind: SubmechanismKind
    root: str
    joints: tuple[TreeJoint, ...]
    frames: tuple[TreeFrame, ...]
    cuts: tuple[CutJoint, ...]
    independent: tuple[str, ...]
    actuated: tuple[str, ...]
    actuator_names: tuple[str, ...]

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the submechanism's tree joints, parents first."""
        return tuple(j.name for j in self.joints)

    @property
    def constraint_count(self) -> int:
        """Number of scalar loop-closure constraints (n_c of this submechanism)."""
        return sum(cut.size for cut in self.cuts)


@dataclass(frozen=True)
class SpanningTree:
    """The whole spanning tree: root body, bodies, submechanisms in series, extra frames."""

    root: str
    bodies: tuple[Body, ...]
    submechanisms: tuple[Submechanism, ...]
    frames: tuple[TreeFrame, ...] = field(default=())

    @property
    def joints(self) -> tuple[TreeJoint, ...]:
        """All tree joints, submechanism by submechanism (the internal order)."""
        return tuple(j for sub in self.submechanisms for j in sub.joints)

    def all_frames(self) -> tuple[TreeFrame, ...]:
        """Operational frames and every cut-joint frame."""
        return self.frames + tuple(f for sub in self.submechanisms for f in sub.frames)


def _fmt(values: tuple[float, ...] | np.ndarray) -> str:
    return " ".join(f"{float(v):.12g}" for v in values)


def to_urdf(tree: SpanningTree, robot_name: str = "recupera_reha_hybrid") -> str:
    """URDF XML of the spanning tree; cut-joint and operational frames are fixed links."""
    root = ET.Element("robot", name=robot_name)
    for body in tree.bodies:
        link = ET.SubElement(root, "link", name=body.name)
        if body.mass_kg > 0.0:
            inertial = ET.SubElement(link, "inertial")
            ET.SubElement(inertial, "origin", xyz=_fmt(body.com_m), rpy="0 0 0")
            ET.SubElement(inertial, "mass", value=f"{body.mass_kg:.12g}")
            i = body.inertia
            ET.SubElement(
                inertial,
                "inertia",
                ixx=f"{i[0, 0]:.12g}",
                ixy=f"{i[0, 1]:.12g}",
                ixz=f"{i[0, 2]:.12g}",
                iyy=f"{i[1, 1]:.12g}",
                iyz=f"{i[1, 2]:.12g}",
                izz=f"{i[2, 2]:.12g}",
            )
    for frame in tree.all_frames():
        ET.SubElement(root, "link", name=frame.name)
    for joint in tree.joints:
        element = ET.SubElement(root, "joint", name=joint.name, type=joint.kind)
        ET.SubElement(element, "parent", link=joint.parent)
        ET.SubElement(element, "child", link=joint.child)
        ET.SubElement(element, "origin", xyz=_fmt(joint.origin_m), rpy="0 0 0")
        ET.SubElement(element, "axis", xyz=_fmt(joint.axis))
        ET.SubElement(
            element,
            "limit",
            lower=f"{joint.lower:.12g}",
            upper=f"{joint.upper:.12g}",
            effort="0",
            velocity="0",
        )
    for frame in tree.all_frames():
        element = ET.SubElement(root, "joint", name=f"{frame.name}_fixed", type="fixed")
        ET.SubElement(element, "parent", link=frame.body)
        ET.SubElement(element, "child", link=frame.name)
        ET.SubElement(element, "origin", xyz=_fmt(frame.offset_m), rpy="0 0 0")
    ET.indent(root)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def to_pinocchio(urdf: str) -> pin.Model:
    """Pinocchio model of the spanning-tree URDF with a free-flyer root joint "root_joint"."""
    return pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
