"""Fault classes and the stop category each one maps to (IEC 60204-1), in one table.

On a worn exoskeleton a category 0 stop (torque off at once) can drop the wearer, so every
fault the supervisor can still act on is a controlled stop into a held posture
(category 2: power kept, standstill monitored). The held posture is reached by slowing the
reference down along its own path to standstill, never by freezing the joints where they
are: every motion here is static (the CoM stays over the support polygon at every node:
both soles in double support, the stance sole during a swing), so every pose along the
path is one the robot can hold, and a hold mid-swing keeps the CoM over the stance sole.
Category 0 is listed only where holding is impossible: a drive that has gone to its fault
state has already switched its own torque off; the other drives still hold.

Thresholds are times, not frame counts, so they hold at every cycle rate.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum


class FaultClass(StrEnum):
    """What went wrong; each value is the ``code`` the API reports."""

    OPERATOR_STOP = "operator_stop"
    EMERGENCY_STOP = "emergency_stop"
    CONSOLE_HEARTBEAT_LOST = "console_heartbeat_lost"
    COMMUNICATION_LOSS = "communication_loss"
    FRAME_INTEGRITY = "frame_integrity"
    DRIVE_HEARTBEAT_LOST = "drive_heartbeat_lost"
    DRIVE_EMCY = "drive_emcy"
    DRIVE_FAULT = "drive_fault"
    BUS_ERROR = "bus_error"
    TRACKING_ERROR = "tracking_error"
    COMMAND_LIMIT = "command_limit"
    LOOP_DEADLINE = "loop_deadline"
    WATCHDOG = "watchdog"
    INTERNAL_ERROR = "internal_error"


@dataclass(frozen=True)
class Reaction:
    """Stop category (0, 1 or 2), the ramp to standstill [s] and whether it is a fault
    (False: a person asked for the stop; the session still ends aborted)."""

    category: int
    ramp_s: float
    is_fault: bool
    why: str


# A person's stop ramps down over STOP_RAMP_S; a fault or an emergency stop over
# QUICK_STOP_RAMP_S (CiA 402 quick-stop deceleration, also configured in the drives as their
# own reaction to a lost master, 0x6007 = quick stop, 0x605A = 6: stay in quick stop active).
STOP_RAMP_S = 0.5
QUICK_STOP_RAMP_S = 0.2

F = FaultClass
REACTIONS: dict[FaultClass, Reaction] = {
    F.OPERATOR_STOP: Reaction(2, STOP_RAMP_S, False, "the therapist's stop"),
    F.EMERGENCY_STOP: Reaction(2, QUICK_STOP_RAMP_S, False, "hold the wearer, fastest ramp"),
    F.CONSOLE_HEARTBEAT_LOST: Reaction(2, STOP_RAMP_S, True, "nobody is watching"),
    F.COMMUNICATION_LOSS: Reaction(
        2, QUICK_STOP_RAMP_S, True, ">= 25 ms without status: drives quick-stop on their own"
    ),
    F.FRAME_INTEGRITY: Reaction(2, QUICK_STOP_RAMP_S, True, "CRC/counter errors past budget"),
    F.DRIVE_HEARTBEAT_LOST: Reaction(2, QUICK_STOP_RAMP_S, True, "a drive fell silent"),
    F.DRIVE_EMCY: Reaction(2, QUICK_STOP_RAMP_S, True, "a drive reported an error"),
    F.DRIVE_FAULT: Reaction(0, 0.0, True, "that drive switched its torque off itself"),
    F.BUS_ERROR: Reaction(2, QUICK_STOP_RAMP_S, True, "error-passive or bus-off"),
    F.TRACKING_ERROR: Reaction(2, QUICK_STOP_RAMP_S, True, "measured left the reference"),
    F.COMMAND_LIMIT: Reaction(2, QUICK_STOP_RAMP_S, True, "a set-point outside Table I"),
    F.LOOP_DEADLINE: Reaction(2, QUICK_STOP_RAMP_S, True, "the loop overran its budget"),
    F.WATCHDOG: Reaction(2, QUICK_STOP_RAMP_S, True, "the loop missed its window"),
    F.INTERNAL_ERROR: Reaction(2, QUICK_STOP_RAMP_S, True, "an unexpected exception"),
}


@dataclass(frozen=True)
class Fault:
    """One recorded fault: class, the actuator concerned (or None), message, time [s] of
    the supervisor's monotonic clock."""

    code: FaultClass
    actuator: str | None
    message: str
    at_s: float

    @property
    def reaction(self) -> Reaction:
        """The stop this fault calls for."""
        return REACTIONS[self.code]
