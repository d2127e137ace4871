"""Errors of the hybrid (closed-loop) model; one base class, subclasses carry what went wrong."""

from __future__ import annotations

import solver.native.errors


class HybridModelError(Exception):
    """Base class of every error raised by `solver.hybrid`."""


class OutOfRange(HybridModelError):
    """An independent joint value lies outside its Table II range (m or rad)."""

    def __init__(self, joint: str, value: float, lower: float, upper: float):
        self.joint = joint
        self.value = value
        self.lower = lower
        self.upper = upper
        super().__init__(
            f"joint {joint} = {value:.6g} is outside its Table II range [{lower:g}, {upper:g}]"
        )


class ActuatorOutOfRange(HybridModelError):
    """A configuration needs an actuator position outside its Table I range (m or rad)."""

    def __init__(self, actuator: str, value: float, lower: float, upper: float):
        self.actuator = actuator
        self.value = value
        self.lower = lower
        self.upper = upper
        super().__init__(
            f"actuator {actuator} would be at {value:.6g}, outside its Table I range "
            f"[{lower:g}, {upper:g}]: the configuration is not reachable"
        )


class LoopClosureError(HybridModelError):
    """Newton's method did not close the loops of a submechanism.

    ``residual`` is the 2-norm of the constraint vector (m) after ``iterations`` iterations.
    """

    def __init__(self, submechanism: str, residual: float, iterations: int, tolerance: float):
        self.submechanism = submechanism
        self.residual = residual
        self.iterations = iterations
        self.tolerance = tolerance
        super().__init__(
            f"loop closure of {submechanism} failed: residual {residual:.3e} m after "
            f"{iterations} iterations (tolerance {tolerance:.1e} m)"
        )


class InvalidInput(HybridModelError):
    """An input array has the wrong shape or holds non-finite values."""

    def __init__(self, name: str, detail: str):
        self.name = name
        self.detail = detail
        super().__init__(f"{name}: {detail}")


class UnknownFrame(HybridModelError):
    """A contact wrench names a frame that the spanning tree does not have."""

    def __init__(self, frame: str):
        self.frame = frame
        super().__init__(f"no frame {frame!r} in the spanning-tree model")


class CompilationError(HybridModelError, solver.native.errors.CompilationError):
    """The C code generated for the real-time functions could not be compiled (or loaded)."""

    def __init__(self, command: str, stderr: str, what: str = "the hybrid model"):
        super().__init__(command, stderr, what)


class AssemblyModeError(HybridModelError):
    """A configuration lies in another assembly mode than the mechanism is built in.

    ``determinant``: det of the twist Jacobian there; ``design_sign``: its sign at the design
    pose. Both modes give the same actuator positions, only the design one is the real robot.
    """

    def __init__(self, submechanism: str, determinant: float, design_sign: float):
        self.submechanism = submechanism
        self.determinant = determinant
        self.design_sign = design_sign
        super().__init__(
            f"{submechanism} is in another assembly mode: det of its twist Jacobian is "
            f"{determinant:.3e}, the design mode has sign {design_sign:+.0f}"
        )


class NearSingularity(HybridModelError):
    """A configuration is too close to a singularity of a parallel mechanism.

    ``condition``: the Frobenius condition number of the twist Jacobian, above ``limit``.
    """

    def __init__(self, submechanism: str, condition: float, limit: float):
        self.submechanism = submechanism
        self.condition = condition
        self.limit = limit
        super().__init__(
            f"{submechanism} is near a singularity: twist-Jacobian condition number "
            f"{condition:.4g} is above the limit {limit:g}"
        )
