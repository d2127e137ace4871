"""A motion planned from the robot's measured pose: the service fills in where it starts.

A request with ``params.start == "measured"`` gets ``start_joints_rad``, the independent
joints the hardware supervisor measures now (``pose`` on its channel), so the job plans
from where the robot is and the trajectory records it. What the client sent as
``start_joints_rad`` is replaced: the pose comes from the robot, not from a client. The
robot must stand on both soles (after a completed motion, or a stop in a double-support
phase); a robot held on one sole is refused with what to do instead (docs/supervisor.md,
"Start from the measured pose"). The pre-flight's start check then refuses to arm the
motion if the robot has moved since.
"""

from __future__ import annotations

from typing import Any

from solver.model import SOLE_FRAMES, independent_joint_names
from solver.ocp.params import MEASURED


class StartRefused(Exception):
    """The measured pose is not one a motion can start from; ``reason`` says why."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


def wants_measured_start(params: dict[str, Any]) -> bool:
    """Whether the motion is to start from the robot's measured pose."""
    return params.get("start") == MEASURED


def with_measured_start(params: dict[str, Any], pose: dict[str, Any]) -> dict[str, Any]:
    """``params`` with ``start_joints_rad`` from the supervisor's ``pose`` report.

    Raises StartRefused when the robot does not stand on both soles.
    """
    on_floor = set(pose["soles_in_contact"])
    if on_floor != set(SOLE_FRAMES):
        lifted = ", ".join(s.removesuffix("_sole") for s in SOLE_FRAMES if s not in on_floor)
        raise StartRefused(
            f"the robot holds on one sole (the {lifted} foot is in the air, as after a stop "
            "mid-swing); a motion starts from the measured pose only with both soles on the "
            "floor. Secure the wearer (harness or assistants), release the drives and set "
            "both feet on the floor by hand, then plan from the measured pose"
        )
    joints = pose["joints"]
    return {
        **params,
        "start_joints_rad": [float(joints[name]) for name in independent_joint_names()],
    }
