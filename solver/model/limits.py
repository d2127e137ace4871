"""Joint ranges (paper Table II) and actuator limits (paper Table I) as data.

Every other module reads limits from here; nothing else writes a limit down twice.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

JointKind = Literal["prismatic", "revolute"]
ActuatorKind = Literal["linear", "rotary"]

LEG_SIDES: tuple[str, ...] = ("right", "left")


@dataclass(frozen=True)
class JointRange:
    """Range of one independent joint: [lower, upper] in m (prismatic) or rad (revolute)."""

    lower: float
    upper: float


@dataclass(frozen=True)
class ActuatorSpec:
    """One actuator of paper Table I.

    ``limit`` is the peak force in N (linear) or torque in Nm (rotary); ``max_velocity`` in
    m/s or rad/s; ``lower``/``upper`` the range of motion in m or rad.
    """

    name: str
    kind: ActuatorKind
    submechanism: str
    limit: float
    max_velocity: float
    lower: float
    upper: float


# Paper Table II, per joint *kind* (the same numbers for both legs; the left/right mirror is
# in the joint axes, see docs/model.md, so a positive hip roll is abduction on either leg).
TABLE_II: dict[str, JointRange] = {
    "spine_x": JointRange(-0.143, 0.122),
    "spine_y": JointRange(-0.153, 0.153),
    "spine_z": JointRange(-0.056, 0.057),
    "spine_roll": JointRange(-0.576, 0.585),
    "spine_pitch": JointRange(-0.576, 0.576),
    "spine_yaw": JointRange(-1.518, 1.518),
    "knee": JointRange(-0.064, 0.09),
    "hip_roll": JointRange(-0.349, 0.646),
    "hip_pitch": JointRange(-0.262, 0.611),
    "hip_yaw": JointRange(-0.349, 0.646),
    "ankle_roll": JointRange(-0.349, 0.646),
    "ankle_pitch": JointRange(-0.262, 0.611),
    "ankle_yaw": JointRange(-0.349, 0.646),
}

# Paper Table I, per actuator group: (kind, force N / torque Nm, max velocity, range).
_TABLE_I_GROUPS: dict[str, tuple[ActuatorKind, float, float, float, float]] = {
    "spine": ("linear", 570.0, 0.34, 0.0, 0.11),
    "knee": ("linear", 662.0, 0.34, -0.064, 0.09),
    "hip": ("rotary", 176.0, 2.39, -0.436, 0.436),
    "ankle": ("rotary", 28.0, 7.17, -0.436, 0.436),
}

SPINE_JOINTS: tuple[str, ...] = (
    "spine_x",
    "spine_y",
    "spine_z",
    "spine_roll",
    "spine_pitch",
    "spine_yaw",
)
LEG_JOINT_KINDS: tuple[str, ...] = (
    "hip_roll",
    "hip_pitch",
    "hip_yaw",
    "knee",
    "ankle_roll",
    "ankle_pitch",
    "ankle_yaw",
)


def independent_joint_names() -> tuple[str, ...]:
    """The 20 independent joints in the paper's order: spine, right leg, left leg."""
    legs = tuple(f"{side}_{kind}" for side in LEG_SIDES for kind in LEG_JOINT_KINDS)
    return SPINE_JOINTS + legs


def joint_kind_of(joint_name: str) -> str:
    """Table II key of a joint name (``left_hip_roll`` -> ``hip_roll``)."""
    for side in LEG_SIDES:
        if joint_name.startswith(side + "_"):
            return joint_name[len(side) + 1 :]
    return joint_name


def joint_range(joint_name: str) -> JointRange:
    """Table II range of an independent joint, in m or rad."""
    return TABLE_II[joint_kind_of(joint_name)]


def _group(name: str, group: str, submechanism: str) -> ActuatorSpec:
    kind, limit, velocity, lower, upper = _TABLE_I_GROUPS[group]
    return ActuatorSpec(name, kind, submechanism, limit, velocity, lower, upper)


def actuators() -> tuple[ActuatorSpec, ...]:
    """The 20 actuators of Table I in submechanism order S1..S7 (spine, right, left leg)."""
    specs = [_group(f"spine_actuator_{i}", "spine", "S1_spine") for i in range(1, 7)]
    for side, first in zip(LEG_SIDES, (2, 5), strict=True):
        hip, knee, ankle = (
            f"S{first}_{side}_hip",
            f"S{first + 1}_{side}_knee",
            f"S{first + 2}_{side}_ankle",
        )
        specs += [_group(f"{side}_hip_motor_{i}", "hip", hip) for i in range(1, 4)]
        specs.append(_group(f"{side}_knee_actuator", "knee", knee))
        specs += [_group(f"{side}_ankle_motor_{i}", "ankle", ankle) for i in range(1, 4)]
    return tuple(specs)


@dataclass(frozen=True)
class JointEffortLimit:
    """Effort and speed bound of an independent joint of the tree abstraction.

    ``effort`` in N (prismatic) or Nm (revolute), ``velocity`` in m/s or rad/s. These are the
    bounds the optimal control uses directly on the tree abstraction; the exact limits live in
    actuator space (Table I) and are checked through the hybrid model.
    """

    effort: float
    velocity: float


# Reasoning in docs/model.md ("Effort limits of the tree abstraction").
JOINT_EFFORT_LIMITS: dict[str, JointEffortLimit] = {
    "spine_x": JointEffortLimit(570.0, 0.34),
    "spine_y": JointEffortLimit(570.0, 0.34),
    "spine_z": JointEffortLimit(1140.0, 0.34),
    "spine_roll": JointEffortLimit(57.0, 1.5),
    "spine_pitch": JointEffortLimit(57.0, 1.5),
    "spine_yaw": JointEffortLimit(57.0, 1.5),
    "knee": JointEffortLimit(662.0, 0.34),
    "hip_roll": JointEffortLimit(176.0, 2.39),
    "hip_pitch": JointEffortLimit(176.0, 2.39),
    "hip_yaw": JointEffortLimit(176.0, 2.39),
    "ankle_roll": JointEffortLimit(28.0, 7.17),
    "ankle_pitch": JointEffortLimit(28.0, 7.17),
    "ankle_yaw": JointEffortLimit(28.0, 7.17),
}


def joint_effort_limit(joint_name: str) -> JointEffortLimit:
    """Effort and speed bound of an independent joint (see :class:`JointEffortLimit`)."""
    return JOINT_EFFORT_LIMITS[joint_kind_of(joint_name)]
