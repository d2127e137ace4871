"""Named reference postures of the tree abstraction: joint values and base placement.

Each posture gives the 20 independent-joint values; the floating base is then placed so that
both soles lie flat on the ground plane z = 0 (the legs are symmetric, so one base height
and pitch serve both feet).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from solver.model.errors import UnknownPosture
from solver.model.robot import SOLE_FRAMES, ExoModel

# Joint values in m (spine translations, knee) or rad; unnamed joints are zero.
POSTURE_JOINTS: dict[str, dict[str, float]] = {
    "standing": {},
    "sitting": {
        # The chair posture: knee actuators near the end of their stroke (legs 8 cm
        # shorter), legs tilted back by ankle plantarflexion so the hips move back and down
        # as onto a chair, hips flexed so the pelvis leans forward, and the spine carrying
        # the backpack forward to keep the centre of mass over the feet (docs/model.md).
        "knee": 0.08,
        "ankle_pitch": -0.10,
        "hip_pitch": 0.30,
        "spine_pitch": 0.10,
        "spine_x": 0.10,
    },
}


def posture_names() -> tuple[str, ...]:
    """Names of the reference postures."""
    return tuple(POSTURE_JOINTS)


def posture(exo: ExoModel, name: str) -> np.ndarray:
    """Configuration q (nq) of a named posture with both soles flat on z = 0."""
    if name not in POSTURE_JOINTS:
        raise UnknownPosture(name, posture_names())
    joints = np.zeros(len(exo.joint_names))
    for i, joint_name in enumerate(exo.joint_names):
        kind = joint_name.removeprefix("right_").removeprefix("left_")
        joints[i] = POSTURE_JOINTS[name].get(kind, 0.0)
    return placed_on_floor(exo, joints, SOLE_FRAMES[0])


def placed_on_floor(exo: ExoModel, joints: np.ndarray, stance_frame: str) -> np.ndarray:
    """Configuration q (nq) of the independent joints ``joints`` [m, rad] (in
    ``exo.joint_names`` order) with the base placed so that the sole ``stance_frame`` lies
    flat on z = 0 where it lies in the zero posture: the foot stays where it stands and the
    body moves above it. The other sole goes wherever the joints put it."""
    model = exo.model
    q = pin.neutral(model)
    for joint_name, value in zip(exo.joint_names, joints, strict=True):
        q[exo.joint_q_index(joint_name)] = value
    sole_in_base = exo.frame_placement(q, stance_frame)
    sole_at_zero = exo.frame_placement(pin.neutral(model), stance_frame)
    sole_in_world = pin.SE3(np.eye(3), sole_at_zero.translation - [0.0, 0.0, _sole_z(exo)])
    q[:7] = pin.SE3ToXYZQUAT(sole_in_world * sole_in_base.inverse())
    return q


def _sole_z(exo: ExoModel) -> float:
    """Height of the sole below the base origin in the zero posture, in m (negative)."""
    return float(exo.frame_placement(pin.neutral(exo.model), SOLE_FRAMES[0]).translation[2])
