"""Errors of the forward simulation; one base class, subclasses carry what went wrong."""

from __future__ import annotations


class ReplayError(Exception):
    """Base class of every error raised while forward-simulating a trajectory."""


class ModelMismatch(ReplayError):
    """The trajectory was planned for another model than the one given to simulate it."""

    def __init__(self, expected: str, given: str):
        self.expected = expected
        self.given = given
        super().__init__(
            f"trajectory was planned for model {expected[:12]}..., not {given[:12]}..."
        )


class InvalidGainScale(ReplayError):
    """The PD gain scale factor is not a positive finite number."""

    def __init__(self, scale: float):
        self.scale = scale
        super().__init__(f"PD gain scale must be a positive finite number, got {scale!r}")
