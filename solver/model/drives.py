"""The drives' reflected inertia, lumped at the independent joints (the model's armature).

The paper's drives have a high gear ratio ("the drives are not mechanically transparent",
Sec. V), so each motor's rotor, seen through its transmission, adds an inertia
I_a = J_rotor * r^2 to its actuator, r the transmission ratio (rad of rotor per rad or per m
of actuator). No datasheet of the Recupera-Reha drives is public; the model's geometry and
masses are ours to design (docs/model.md), and so are these, from two assumptions per drive:

- every motor runs at :data:`MOTOR_SPEED_RAD_S` (5000 rpm) when its actuator moves at its
  Table I velocity limit, so r = MOTOR_SPEED_RAD_S / v_max: 219 for the hip motors
  (2.39 rad/s), 73 for the ankle motors (7.17 rad/s), 1541 rad/m for the spine and knee
  actuators (0.34 m/s, a 4.1 mm screw lead);
- the rotor inertias of :data:`ROTOR_INERTIA_KGM2`, those of brushless motors of the power
  each drive needs (hip 176 Nm x 2.39 rad/s = 420 W, knee 662 N x 0.34 m/s = 225 W).

Per actuator that gives 0.48 kg m^2 (hip), 0.016 kg m^2 (ankle), 7.1 kg (spine) and 11.9 kg
(knee). The tree abstraction has no actuators, so the inertia is lumped at the independent
joints as Pinocchio's ``model.armature`` (added to the diagonal of M(q) by CRBA, ABA and
RNEA, hence by Crocoddyl; our CasADi dynamics and the MuJoCo replay add the same): the
diagonal of G_a^T diag(I_a) G_a at the design configuration y = 0, G_a = d(actuators)/dy of
the hybrid model (:data:`JOINT_ARMATURE`, checked against it by
``tests/model/test_drives.py``). The hybrid model's actuation-space inverse dynamics lumps
the same armature at the same joints, so the two models agree; what the lumping leaves out
is the coupling of a module's motors (off-diagonal terms up to 0.62 of the diagonal ones in
the hip and ankle modules) and its change with the configuration.

Why it matters beyond realism: without it the hip yaw (0.014 kg m^2 of link inertia
against 176 Nm) makes the contact dynamics stiff, and Box-FDDP's rollouts diverge at full
step; with it (and the fine level's regularisation) the cold default walk takes 4,232
knot-iterations instead of 7,682 (docs/ocp.md, "The drives' inertia").
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from solver.model.limits import ActuatorSpec, independent_joint_names

MOTOR_SPEED_RAD_S = 5000.0 * 2.0 * np.pi / 60.0  # rotor speed at the actuator's v_max [rad/s]
ROTOR_INERTIA_KGM2 = {"spine": 3.0e-6, "hip": 1.0e-5, "knee": 5.0e-6, "ankle": 3.0e-6}

# diag(G_a^T diag(I_a) G_a) at y = 0 [kg for spine x/y/z and the knees, kg m^2 otherwise],
# in the order of the 20 independent joints (one leg's values for both legs, symmetric)
_SPINE = {"x": 1.38, "y": 1.38, "z": 40.0, "roll": 0.128, "pitch": 0.128, "yaw": 0.0108}
_LEG = {
    "hip_roll": 0.497,
    "hip_pitch": 0.473,
    "hip_yaw": 0.505,
    "knee": 11.9,
    "ankle_roll": 0.0166,
    "ankle_pitch": 0.0174,
    "ankle_yaw": 0.0159,
}


def _joint_armature(name: str) -> float:
    if name.startswith("spine_"):
        return _SPINE[name.removeprefix("spine_")]
    return _LEG[name.split("_", 1)[1]]


JOINT_ARMATURE: tuple[float, ...] = tuple(_joint_armature(n) for n in independent_joint_names())


def drive_group(actuator: ActuatorSpec) -> str:
    """The drive kind of an actuator: a key of :data:`ROTOR_INERTIA_KGM2`."""
    for group in ROTOR_INERTIA_KGM2:
        if group in actuator.name:
            return group
    raise KeyError(f"no drive assumption for actuator {actuator.name!r}")


def reflected_inertia(actuator: ActuatorSpec) -> float:
    """The rotor's inertia seen at the actuator [kg m^2 rotary, kg linear]: J_rotor r^2."""
    ratio = MOTOR_SPEED_RAD_S / actuator.max_velocity
    return ROTOR_INERTIA_KGM2[drive_group(actuator)] * ratio**2


def joint_armature() -> NDArray[np.float64]:
    """The 20 independent joints' armature [kg or kg m^2], model order."""
    return np.array(JOINT_ARMATURE)
