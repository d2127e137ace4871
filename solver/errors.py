"""Errors of motion generation (``solver.ocp``, ``solver.trajectory``, ``solver.jobs``).

One base class, :class:`SolverError`; each subclass carries the data needed to act on it.
"""

from __future__ import annotations


class SolverError(Exception):
    """Base class of every error raised while building, solving or storing a motion."""


class InvalidParameters(SolverError):
    """A motion parameter is missing, unknown or out of its documented range."""

    def __init__(self, field: str, reason: str):
        self.field = field
        self.reason = reason
        super().__init__(f"invalid parameter {field!r}: {reason}")


class Infeasible(SolverError):
    """The requested motion violates a physical limit of the exoskeleton.

    ``limit`` names the violated limit (for example ``"right_knee range [-0.064, 0.09] m
    (Table II)"``); ``detail`` says by how much and why.
    """

    def __init__(self, limit: str, detail: str):
        self.limit = limit
        self.detail = detail
        super().__init__(f"infeasible: {limit}: {detail}")


class UnknownBackend(SolverError):
    """The requested solver backend does not exist."""

    def __init__(self, name: str, known: tuple[str, ...]):
        self.name = name
        self.known = known
        super().__init__(f"unknown backend {name!r}; known backends: {', '.join(known)}")


class SolverFailed(SolverError):
    """The backend diverged (non-finite states, torques or forces): no trajectory to keep."""

    def __init__(self, backend: str, detail: str):
        self.backend = backend
        self.detail = detail
        super().__init__(f"{backend} solver failed: {detail}")


class JobCancelled(SolverError):
    """The caller asked to stop the solve (``should_cancel()`` returned True)."""

    def __init__(self, iteration: int):
        self.iteration = iteration
        super().__init__(f"solve cancelled at iteration {iteration}")


class InvalidTrajectoryFile(SolverError):
    """A trajectory file cannot be read: wrong format, other version or corrupted."""

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(f"invalid trajectory file: {reason}")


class Refusal(InvalidParameters, Infeasible):
    """A motion refused before any solve: one parameter is too small for the wearer's load.

    Both a bad parameter (``field``, the class's FIELD, so the service answers 422 naming
    it) and an infeasible motion (``limit`` names the Table I actuator). ``required``: the
    least value of the parameter that makes the motion feasible, None when none does.
    """

    FIELD = ""

    def __init__(self, limit: str, detail: str, required: float | None):
        self.field = self.FIELD
        self.limit = limit
        self.detail = detail
        self.reason = f"{limit}: {detail}"
        self.required = required
        SolverError.__init__(self, f"infeasible: {limit}: {detail}")


class InsufficientSupport(Refusal):
    """The motion needs more body-weight support (a fraction 0-1) than requested."""

    FIELD = "body_weight_support"


class InsufficientDuration(Refusal):
    """The motion is too fast: along its reference an actuator limit binds; ``required`` is
    the least ``duration_s`` in [s]."""

    FIELD = "duration_s"
