"""Parametric description of the tree-abstraction exoskeleton: links, joints, geometry.

Floating base (the pelvis) + 20 independent joints (paper Sec. II-D, Fig. 5). All lengths in
m, masses in kg, inertias in kg m^2, angles in rad. The reasoning behind every number is in
docs/model.md; change a number here and the URDF, the Pinocchio model and the tests follow.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from solver.model.inertia import Inertial, Vector3, box_inertial
from solver.model.limits import (
    LEG_SIDES,
    JointRange,
    independent_joint_names,
    joint_effort_limit,
    joint_range,
)

ShapeKind = Literal["box", "cylinder"]
JointType = Literal["revolute", "prismatic", "fixed"]

TOTAL_MASS_KG = 34.68  # paper Sec. II-B, the robot alone


@dataclass(frozen=True)
class Dimensions:
    """Exoskeleton geometry in m, for an adult wearer of about 1.75 m (docs/model.md)."""

    hip_half_width_m: float = 0.115
    thigh_length_m: float = 0.42
    shank_length_m: float = 0.40
    ankle_height_m: float = 0.095
    sole_length_m: float = 0.26
    sole_width_m: float = 0.12
    sole_forward_offset_m: float = 0.03
    spine_origin_m: tuple[float, float, float] = (-0.06, 0.0, 0.25)
    wearer_leg_medial_offset_m: float = 0.025

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if name.endswith("_m") and not isinstance(value, tuple) and value <= 0.0:
                raise ValueError(f"dimension {name} must be positive, got {value!r} m")

    @property
    def leg_length_m(self) -> float:
        """Hip centre to sole at zero knee stroke, in m."""
        return self.thigh_length_m + self.shank_length_m + self.ankle_height_m


@dataclass(frozen=True)
class Masses:
    """Link masses in kg; the defaults sum to the paper's 34.68 kg (docs/model.md)."""

    pelvis_kg: float = 8.50
    spine_intermediate_kg: float = 0.10  # each of the five links between pelvis and backpack
    backpack_kg: float = 9.88
    hip_intermediate_kg: float = 0.30  # hip roll and hip pitch links, each
    thigh_kg: float = 3.40
    shank_kg: float = 2.50
    ankle_intermediate_kg: float = 0.15  # ankle roll and ankle pitch links, each
    foot_kg: float = 1.10

    def total_kg(self) -> float:
        """Total mass of the robot in kg."""
        leg = (
            2 * self.hip_intermediate_kg
            + self.thigh_kg
            + self.shank_kg
            + 2 * self.ankle_intermediate_kg
            + self.foot_kg
        )
        return self.pelvis_kg + 5 * self.spine_intermediate_kg + self.backpack_kg + 2 * leg


@dataclass(frozen=True)
class Shape:
    """Visual primitive: box of ``size_m`` (x, y, z) or cylinder (radius, length) along z."""

    kind: ShapeKind
    size_m: tuple[float, ...]
    origin_m: tuple[float, float, float]


@dataclass(frozen=True)
class Link:
    """A rigid body: inertial in its own frame and visual shapes."""

    name: str
    inertial: Inertial
    shapes: tuple[Shape, ...] = ()


@dataclass(frozen=True)
class Joint:
    """A joint between ``parent`` and ``child`` links.

    ``origin_m`` places the joint (and the child frame) in the parent frame at zero joint
    position; ``axis`` is a unit vector in that frame. ``range`` is in m or rad, ``effort`` in
    N or Nm, ``velocity`` in m/s or rad/s; ``positive`` says what a positive value does.
    """

    name: str
    type: JointType
    parent: str
    child: str
    origin_m: tuple[float, float, float]
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)
    range: JointRange | None = None
    effort: float = 0.0
    velocity: float = 0.0
    positive: str = ""


@dataclass(frozen=True)
class Description:
    """The whole tree abstraction: links, joints (parents before children) and parameters."""

    links: tuple[Link, ...]
    joints: tuple[Joint, ...]
    dimensions: Dimensions
    masses: Masses
    extra_mass_kg: float = 0.0  # the wearer's body mass when one is attached
    frames: dict[str, str] = field(default_factory=dict)  # frame name -> parent link

    def link(self, name: str) -> Link:
        """The link called ``name``."""
        return next(link for link in self.links if link.name == name)

    def independent_joints(self) -> tuple[Joint, ...]:
        """The 20 moving joints, in the paper's order."""
        by_name = {joint.name: joint for joint in self.joints}
        return tuple(by_name[name] for name in independent_joint_names())

    def with_link_inertial(self, name: str, inertial: Inertial) -> Description:
        """A copy with one link's inertial replaced."""
        links = tuple(
            replace(lk, inertial=inertial) if lk.name == name else lk for lk in self.links
        )
        return replace(self, links=links)


def _small_link(name: str, mass_kg: float, edge_m: float = 0.05) -> Link:
    box = (edge_m, edge_m, edge_m)
    return Link(name, box_inertial(mass_kg, box, np.zeros(3)), (Shape("box", box, (0, 0, 0)),))


def _bar_link(name: str, mass_kg: float, length_m: float, width_m: float) -> Link:
    """A link hanging down its z axis from its frame origin, CoM at mid-length."""
    size = (width_m, width_m, length_m)
    centre = np.array([0.0, 0.0, -length_m / 2])
    shape = Shape("box", size, tuple(centre))
    return Link(name, box_inertial(mass_kg, size, centre), (shape,))


def _independent(
    name: str,
    jtype: JointType,
    parent: str,
    child: str,
    origin: Vector3 | tuple[float, float, float],
    axis: tuple[float, float, float],
    positive: str,
) -> Joint:
    limit = joint_effort_limit(name)
    return Joint(
        name,
        jtype,
        parent,
        child,
        tuple(float(x) for x in origin),
        axis,
        joint_range(name),
        limit.effort,
        limit.velocity,
        positive,
    )


def _spine(dims: Dimensions, masses: Masses) -> tuple[list[Link], list[Joint]]:
    axes = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
    chain = [
        ("spine_x", "prismatic", "x", "forward"),
        ("spine_y", "prismatic", "y", "left"),
        ("spine_z", "prismatic", "z", "up"),
        ("spine_roll", "revolute", "x", "lean right"),
        ("spine_pitch", "revolute", "y", "lean forward"),
        ("spine_yaw", "revolute", "z", "turn left"),
    ]
    links: list[Link] = []
    joints: list[Joint] = []
    parent = "pelvis"
    for index, (name, jtype, axis, positive) in enumerate(chain):
        child = "backpack_link" if name == "spine_yaw" else f"{name}_link"
        origin = dims.spine_origin_m if index == 0 else (0.0, 0.0, 0.0)
        joints.append(_independent(name, jtype, parent, child, origin, axes[axis], positive))
        if child != "backpack_link":
            links.append(_small_link(child, masses.spine_intermediate_kg, 0.04))
        parent = child
    backpack_size = (0.18, 0.34, 0.40)
    backpack_centre = np.array([-0.06, 0.0, 0.12])
    links.append(
        Link(
            "backpack_link",
            box_inertial(masses.backpack_kg, backpack_size, backpack_centre),
            (Shape("box", backpack_size, tuple(backpack_centre)),),
        )
    )
    return links, joints


def _leg(side: str, dims: Dimensions, masses: Masses) -> tuple[list[Link], list[Joint]]:
    """One leg; the axes mirror so that a positive value means the same motion on both legs."""
    s = 1.0 if side == "left" else -1.0
    p = f"{side}_"
    zero = (0.0, 0.0, 0.0)
    joints = [
        _independent(
            p + "hip_roll",
            "revolute",
            "pelvis",
            p + "hip_roll_link",
            (0.0, s * dims.hip_half_width_m, 0.0),
            (s, 0.0, 0.0),
            "abduction",
        ),
        _independent(
            p + "hip_pitch",
            "revolute",
            p + "hip_roll_link",
            p + "hip_pitch_link",
            zero,
            (0.0, -1.0, 0.0),
            "flexion (thigh forward)",
        ),
        _independent(
            p + "hip_yaw",
            "revolute",
            p + "hip_pitch_link",
            p + "thigh",
            zero,
            (0.0, 0.0, s),
            "external rotation (toes out)",
        ),
        _independent(
            p + "knee",
            "prismatic",
            p + "thigh",
            p + "shank",
            (0.0, 0.0, -dims.thigh_length_m),
            (0.0, 0.0, 1.0),
            "actuator stroke shortening the leg (flexion)",
        ),
        _independent(
            p + "ankle_roll",
            "revolute",
            p + "shank",
            p + "ankle_roll_link",
            (0.0, 0.0, -dims.shank_length_m),
            (-s, 0.0, 0.0),
            "inversion",
        ),
        _independent(
            p + "ankle_pitch",
            "revolute",
            p + "ankle_roll_link",
            p + "ankle_pitch_link",
            zero,
            (0.0, -1.0, 0.0),
            "dorsiflexion (toes up)",
        ),
        _independent(
            p + "ankle_yaw",
            "revolute",
            p + "ankle_pitch_link",
            p + "foot",
            zero,
            (0.0, 0.0, s),
            "external rotation (toes out)",
        ),
    ]
    sole_size = (dims.sole_length_m, dims.sole_width_m, 0.03)
    sole_centre = np.array([dims.sole_forward_offset_m, 0.0, -dims.ankle_height_m + 0.015])
    links = [
        _small_link(p + "hip_roll_link", masses.hip_intermediate_kg, 0.08),
        _small_link(p + "hip_pitch_link", masses.hip_intermediate_kg, 0.08),
        _bar_link(p + "thigh", masses.thigh_kg, dims.thigh_length_m, 0.08),
        _bar_link(p + "shank", masses.shank_kg, dims.shank_length_m, 0.065),
        _small_link(p + "ankle_roll_link", masses.ankle_intermediate_kg, 0.05),
        _small_link(p + "ankle_pitch_link", masses.ankle_intermediate_kg, 0.05),
        Link(
            p + "foot",
            box_inertial(masses.foot_kg, sole_size, sole_centre),
            (Shape("box", sole_size, tuple(sole_centre)),),
        ),
    ]
    return links, joints


def _frames(dims: Dimensions) -> tuple[list[Link], list[Joint], dict[str, str]]:
    """Massless operational frames: both soles (centre of the sole plate) and the backpack."""
    links, joints, frames = [], [], {}
    for side in LEG_SIDES:
        name = f"{side}_sole"
        origin = (dims.sole_forward_offset_m, 0.0, -dims.ankle_height_m)
        joints.append(Joint(f"{name}_fixed", "fixed", f"{side}_foot", name, origin))
        frames[name] = f"{side}_foot"
    joints.append(Joint("backpack_fixed", "fixed", "backpack_link", "backpack", (0.0, 0.0, 0.0)))
    frames["backpack"] = "backpack_link"
    return links, joints, frames


def build_description(
    dimensions: Dimensions | None = None, masses: Masses | None = None
) -> Description:
    """Describe the robot alone (no wearer) from its parameters."""
    dims = dimensions or Dimensions()
    masses = masses or Masses()
    pelvis_size = (0.16, 0.30, 0.14)
    pelvis_centre = np.array([-0.03, 0.0, 0.05])
    links = [
        Link(
            "pelvis",
            box_inertial(masses.pelvis_kg, pelvis_size, pelvis_centre),
            (Shape("box", pelvis_size, tuple(pelvis_centre)),),
        )
    ]
    joints: list[Joint] = []
    for part_links, part_joints in (
        _spine(dims, masses),
        *(_leg(side, dims, masses) for side in LEG_SIDES),
    ):
        links += part_links
        joints += part_joints
    frame_links, frame_joints, frames = _frames(dims)
    return Description(
        tuple(links + frame_links), tuple(joints + frame_joints), dims, masses, frames=frames
    )
