"""Errors raised while turning a Pinocchio model into CasADi expressions."""

from __future__ import annotations


class SymbolicModelError(Exception):
    """Base class of every error raised by `solver.symbolic`."""


class UnsupportedJointError(SymbolicModelError):
    """A joint of the model has a type our spatial algebra does not implement."""

    def __init__(self, joint_id: int, joint_name: str, joint_type: str, supported: tuple[str, ...]):
        self.joint_id = joint_id
        self.joint_name = joint_name
        self.joint_type = joint_type
        self.supported = supported
        super().__init__(
            f"joint {joint_id} '{joint_name}' has unsupported type {joint_type}; "
            f"supported types: {', '.join(supported)}"
        )


class UnknownFrameError(SymbolicModelError):
    """A frame name does not exist in the model."""

    def __init__(self, frame_name: str, available: tuple[str, ...]):
        self.frame_name = frame_name
        self.available = available
        super().__init__(
            f"frame '{frame_name}' is not in the model; available frames: {', '.join(available)}"
        )


class UnknownReferenceFrameError(SymbolicModelError):
    """A reference frame is not one of LOCAL, WORLD, LOCAL_WORLD_ALIGNED."""

    def __init__(self, reference: object):
        self.reference = reference
        super().__init__(
            f"reference frame {reference!r} is not one of pin.LOCAL, pin.WORLD, "
            "pin.LOCAL_WORLD_ALIGNED"
        )


class InvalidContactError(SymbolicModelError):
    """A contact specification is inconsistent (dimension, gains, reference)."""

    def __init__(self, frame_name: str, reason: str):
        self.frame_name = frame_name
        self.reason = reason
        super().__init__(f"contact on frame '{frame_name}': {reason}")


class UnknownActuationError(SymbolicModelError):
    """An actuation kind is not one we know, or does not fit the model."""

    def __init__(self, actuation: str, reason: str):
        self.actuation = actuation
        self.reason = reason
        super().__init__(f"actuation '{actuation}': {reason}")
