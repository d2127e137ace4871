"""Errors of the robot-model package; one base class, subclasses carry what went wrong."""

from __future__ import annotations


class ModelError(Exception):
    """Base class of every error raised while describing or building the robot model."""


class InvalidWearer(ModelError):
    """A wearer parameter is outside what the exoskeleton can carry or fit."""

    def __init__(self, field: str, value: float, lower: float, upper: float, unit: str):
        self.field = field
        self.value = value
        self.lower = lower
        self.upper = upper
        self.unit = unit
        super().__init__(
            f"wearer {field} = {value:g} {unit} is outside [{lower:g}, {upper:g}] {unit}"
        )


class UnknownPosture(ModelError):
    """A named reference posture does not exist."""

    def __init__(self, name: str, known: tuple[str, ...]):
        self.name = name
        self.known = known
        super().__init__(f"unknown posture {name!r}; known postures: {', '.join(known)}")
