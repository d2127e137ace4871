"""The exoskeleton as a Pinocchio model: floating base (pelvis) + 20 independent joints."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin

from solver.model.description import (
    Description,
    Dimensions,
    Joint,
    Masses,
    build_description,
)
from solver.model.drives import joint_armature
from solver.model.limits import independent_joint_names
from solver.model.urdf import to_urdf
from solver.model.wearer import Wearer
from solver.model.wearer_segments import with_wearer

ROOT_JOINT = "root_joint"
SOLE_FRAMES: tuple[str, str] = ("right_sole", "left_sole")
BACKPACK_FRAME = "backpack"


@dataclass(frozen=True)
class ExoModel:
    """A built exoskeleton model: description, URDF text and the Pinocchio model.

    Configuration layout (Pinocchio): q = [base position (m), base quaternion (x, y, z, w),
    20 joint positions (m or rad)], nq = 27; v = [base linear (m/s), base angular (rad/s) in
    the base frame, 20 joint velocities], nv = 26.
    """

    description: Description
    urdf: str
    model: pin.Model
    wearer: Wearer | None = None

    @cached_property
    def identity(self) -> str:
        """Content hash of the model (sha256 of its URDF and of the joints' armature, which
        URDF cannot carry): the model identity of a motion."""
        armature = ",".join(f"{a:.12g}" for a in self.model.armature)
        return hashlib.sha256((self.urdf + "\narmature " + armature).encode()).hexdigest()

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The 20 independent joints in model order."""
        return tuple(self.model.names[2:])

    def frame_id(self, name: str) -> int:
        """Pinocchio id of an operational frame (raises KeyError for an unknown name)."""
        if not self.model.existFrame(name):
            raise KeyError(f"no frame {name!r} in the exoskeleton model")
        return self.model.getFrameId(name)

    def joint_q_index(self, name: str) -> int:
        """Index of an independent joint in q."""
        return self.model.joints[self.model.getJointId(name)].idx_q

    def joint_v_index(self, name: str) -> int:
        """Index of an independent joint in v (and in the 20 joint torques + 6)."""
        return self.model.joints[self.model.getJointId(name)].idx_v

    def total_mass_kg(self) -> float:
        """Total mass in kg (robot plus wearer if any)."""
        return float(pin.computeTotalMass(self.model))

    def com_m(self, q: np.ndarray) -> np.ndarray:
        """Centre of mass in the world frame at configuration ``q``, in m."""
        return np.array(pin.centerOfMass(self.model, self.model.createData(), q))

    def frame_placement(self, q: np.ndarray, frame: str) -> pin.SE3:
        """World placement of an operational frame at ``q``."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, q)
        return data.oMf[self.frame_id(frame)]


def _joint_model(joint: Joint) -> pin.JointModel:
    """Pinocchio joint of a description joint: aligned types for +x/+y/+z, else unaligned."""
    axis = np.asarray(joint.axis, dtype=float)
    aligned = {(1.0, 0.0, 0.0): "X", (0.0, 1.0, 0.0): "Y", (0.0, 0.0, 1.0): "Z"}
    letter = aligned.get(tuple(axis))
    if joint.type == "revolute":
        return (
            getattr(pin, f"JointModelR{letter}")()
            if letter
            else pin.JointModelRevoluteUnaligned(axis)
        )
    return (
        getattr(pin, f"JointModelP{letter}")() if letter else pin.JointModelPrismaticUnaligned(axis)
    )


def _to_pinocchio(description: Description) -> pin.Model:
    """Pinocchio model of the description, joints in description (paper) order.

    Built directly rather than through the URDF parser, which orders sibling branches by
    name; tests check that the parsed URDF is the same model up to that permutation.
    """
    model = pin.Model()
    model.name = "recupera_reha"
    joint_of_link: dict[str, int] = {}
    frame_of_link: dict[str, int] = {}

    def add_body(link_name: str, joint_id: int, placement: pin.SE3) -> None:
        inertial = description.link(link_name).inertial
        model.appendBodyToJoint(
            joint_id,
            pin.Inertia(inertial.mass_kg, inertial.com_m, inertial.inertia_kgm2),
            placement,
        )
        parent_frame = frame_of_link.get(link_name, 0)
        frame_of_link[link_name] = model.addFrame(
            pin.Frame(link_name, joint_id, parent_frame, placement, pin.FrameType.BODY)
        )
        joint_of_link[link_name] = joint_id

    root = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), ROOT_JOINT)
    add_body("pelvis", root, pin.SE3.Identity())
    placement_in_joint = {"pelvis": pin.SE3.Identity()}
    for joint in description.joints:
        parent_joint = joint_of_link[joint.parent]
        placement = placement_in_joint[joint.parent] * pin.SE3(np.eye(3), np.array(joint.origin_m))
        if joint.type == "fixed":
            model.addFrame(
                pin.Frame(
                    joint.child,
                    parent_joint,
                    frame_of_link[joint.parent],
                    placement,
                    pin.FrameType.OP_FRAME,
                )
            )
            continue
        joint_id = model.addJoint(
            parent_joint,
            _joint_model(joint),
            placement,
            joint.name,
            max_effort=np.array([joint.effort]),
            max_velocity=np.array([joint.velocity]),
            min_config=np.array([joint.range.lower]),
            max_config=np.array([joint.range.upper]),
        )
        placement_in_joint[joint.child] = pin.SE3.Identity()
        add_body(joint.child, joint_id, pin.SE3.Identity())
    armature = np.zeros(model.nv)
    armature[6:] = joint_armature()  # the drives' reflected inertia (solver.model.drives)
    model.armature = armature
    return model


def build_model(
    wearer: Wearer | None = None, dimensions: Dimensions | None = None, masses: Masses | None = None
) -> ExoModel:
    """Build the tree-abstraction model, optionally loaded with a wearer's segments."""
    description = build_description(dimensions, masses)
    if wearer is not None:
        description = with_wearer(description, wearer)
    urdf = to_urdf(description)
    model = _to_pinocchio(description)
    names = tuple(model.names[2:])
    if names != independent_joint_names():
        raise AssertionError(f"joint order {names} differs from the paper's order")
    return ExoModel(description, urdf, model, wearer)
