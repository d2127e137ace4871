"""The MuJoCo scene of a replay: the exported tree URDF on a floor, soles that touch it,
and one PD drive per joint.

The robot is loaded from ``ExoModel.urdf``, the text ``exo model export`` writes as
``tree.urdf`` (with the wearer's segment masses when the model has a wearer), by MuJoCo's own
URDF parser: masses, inertias and joint axes come from the file, not from our Pinocchio model
(the tests check that MuJoCo's mass matrix and gravity torques equal Pinocchio's).
Added on top, since a URDF carries neither: a free joint on the pelvis, the floor plane at
z = 0, and one box per sole plate (Dimensions.sole_length_m x sole_width_m x 0.03 m,
massless, bottom face at the sole frame) colliding with the floor only.

Contact: MuJoCo's soft unilateral contact with an elliptic Coulomb cone (condim 3) of the
motion's friction coefficient, ``solref`` = (CONTACT_TIME_CONSTANT_S, 1): a critically
damped contact spring of 5 ms time constant (about 0.5 mm of penetration under the full
weight), which MuJoCo needs at least two time steps to resolve (TIME_STEP_S = 1 ms, the real
robot's 1 kHz loop). The integrator is ``implicitfast``: the PD drives' damping is integrated
implicitly, so the stiff drives of :mod:`solver.replay.gains` stay stable at doubled gains.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from solver.model import SOLE_FRAMES, ExoModel
from solver.replay.gains import PdGains

TIME_STEP_S = 0.001
CONTACT_TIME_CONSTANT_S = 0.005
SOLE_THICKNESS_M = 0.03
FLOOR_GROUP, SOLE_GROUP = 2, 1  # contype / conaffinity bits: soles collide with the floor only


@dataclass(frozen=True)
class Scene:
    """A compiled MuJoCo model and where our coordinates live in it.

    q_index / v_index: qpos / qvel address of each of the 20 joints (model joint order);
    sole_sites: site id of each sole frame (``SOLE_FRAMES`` order); foot_bodies: body id of
    each foot carrying a sole.
    """

    model: mujoco.MjModel
    q_index: NDArray[np.int64]
    v_index: NDArray[np.int64]
    sole_sites: tuple[int, ...]
    foot_bodies: tuple[int, ...]


def _foot_of(sole: str) -> str:
    return sole.removesuffix("_sole") + "_foot"


def build_scene(exo: ExoModel, gains: PdGains, friction_coefficient: float) -> Scene:
    """Compile the scene of ``exo`` with PD drives of ``gains`` and floor friction mu."""
    dims = exo.description.dimensions
    spec = mujoco.MjSpec.from_string(exo.urdf)
    spec.option.timestep = TIME_STEP_S
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.body("pelvis").add_freejoint()
    friction = [friction_coefficient, 0.0, 0.0]
    spec.worldbody.add_geom(
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[20.0, 20.0, 0.1],
        friction=friction,
        contype=FLOOR_GROUP,
        conaffinity=SOLE_GROUP,
    )
    sole_in_foot = np.array([dims.sole_forward_offset_m, 0.0, -dims.ankle_height_m])
    for sole in SOLE_FRAMES:
        foot = spec.body(_foot_of(sole))
        foot.add_geom(
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[dims.sole_length_m / 2, dims.sole_width_m / 2, SOLE_THICKNESS_M / 2],
            pos=sole_in_foot + np.array([0.0, 0.0, SOLE_THICKNESS_M / 2]),
            mass=0.0,
            friction=friction,
            condim=3,
            solref=[CONTACT_TIME_CONSTANT_S, 1.0],
            contype=SOLE_GROUP,
            conaffinity=FLOOR_GROUP,
        )
        foot.add_site(name=sole, pos=sole_in_foot)
    for i, name in enumerate(exo.joint_names):
        # the drives' reflected inertia, which URDF cannot carry (solver.model.drives)
        spec.joint(name).armature = float(exo.model.armature[exo.joint_v_index(name)])
        # force = kp ctrl - kp q - kd v, clipped to the effort limit; ctrl carries the
        # reference and the feed-forward (see replay.simulate.drive_command).
        actuator = spec.add_actuator(name=name, target=name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        actuator.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        actuator.gainprm[0] = gains.kp[i]
        actuator.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        actuator.biasprm[:3] = [0.0, -gains.kp[i], -gains.kd[i]]
        actuator.forcelimited = True
        actuator.forcerange = [-gains.effort[i], gains.effort[i]]
    model = spec.compile()
    return Scene(
        model,
        np.array([model.joint(name).qposadr[0] for name in exo.joint_names]),
        np.array([model.joint(name).dofadr[0] for name in exo.joint_names]),
        tuple(model.site(sole).id for sole in SOLE_FRAMES),
        tuple(model.body(_foot_of(sole)).id for sole in SOLE_FRAMES),
    )


def to_mujoco_qpos(scene: Scene, exo: ExoModel, q: NDArray[np.float64]) -> NDArray[np.float64]:
    """MuJoCo qpos of a Pinocchio configuration (quaternion x, y, z, w -> w, x, y, z)."""
    qpos = np.zeros(scene.model.nq)
    qpos[:3] = q[:3]
    qpos[3] = q[6]
    qpos[4:7] = q[3:6]
    qpos[scene.q_index] = q[7 + np.arange(len(exo.joint_names))]
    return qpos
