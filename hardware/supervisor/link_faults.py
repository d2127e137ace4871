"""From what the cyclic exchange reports to the supervisor's fault classes.

Frames that are missing, late, of the wrong length, with a bad CRC or a counter that did not
advance by 1..MaxDelta are *rejected*: the drive's status is extrapolated from its last
valid one for as long as the loss budget allows, and each rejection is counted. Everything
else a receiver sees is a fault of its own class (``hardware.supervisor.faults``).
"""

from __future__ import annotations

from hardware.canbus import cia402
from hardware.errors import (
    BusErrorPassive,
    BusOff,
    CounterError,
    CrcMismatch,
    DriveStateMismatch,
    EmergencyReceived,
    FollowingErrorReported,
    HeartbeatTimeout,
    InternalLimitActive,
    LateFrame,
    LinkFault,
    MissingFrame,
    NmtStateChanged,
    SendFailed,
    UnexpectedFrame,
    WrongLength,
)
from hardware.supervisor.faults import FaultClass

REJECTED = (MissingFrame, LateFrame, WrongLength, CrcMismatch, CounterError)
COUNTED_ONLY = (UnexpectedFrame,)


def fault_class(fault: LinkFault) -> FaultClass | None:
    """The fault class of a link fault; None for rejected or only-counted frames."""
    if isinstance(fault, REJECTED + COUNTED_ONLY):
        return None
    if isinstance(fault, DriveStateMismatch):
        # a drive in quick stop stopped on its own (0x6007: it lost the master); any other
        # state than the one asked for (fault, disabled) means it switched its torque off
        if fault.actual == cia402.QUICK_STOP_ACTIVE:
            return FaultClass.COMMUNICATION_LOSS
        return FaultClass.DRIVE_FAULT
    if isinstance(fault, HeartbeatTimeout | NmtStateChanged):
        return FaultClass.DRIVE_HEARTBEAT_LOST
    if isinstance(fault, EmergencyReceived):
        return FaultClass.DRIVE_EMCY
    if isinstance(fault, FollowingErrorReported):
        return FaultClass.TRACKING_ERROR
    if isinstance(fault, InternalLimitActive):
        return FaultClass.COMMAND_LIMIT
    if isinstance(fault, BusOff | BusErrorPassive | SendFailed):
        return FaultClass.BUS_ERROR
    return FaultClass.INTERNAL_ERROR


def is_integrity(fault: LinkFault) -> bool:
    """Whether a rejection is an integrity failure (CRC, counter, length), not a loss."""
    return isinstance(fault, CrcMismatch | CounterError | WrongLength)
