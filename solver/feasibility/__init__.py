"""Feasibility of a motion for a wearer before any solve (docs/wearer.md).

``analyse_motion(exo, params)`` says whether the requested body-weight support (and, for a
sit or stand, the duration) suffices, the least one that does and the actuator limit that
binds; ``require_feasible(problem)`` raises :class:`~solver.errors.InsufficientSupport` or
:class:`~solver.errors.InsufficientDuration` where it does not.
"""

from solver.feasibility.analysis import (
    DYNAMIC_FORCE_SHARE,
    STATIC_FORCE_SHARE,
    Feasibility,
    analyse_motion,
    analyse_problem,
    require_feasible,
)

__all__ = [
    "DYNAMIC_FORCE_SHARE",
    "STATIC_FORCE_SHARE",
    "Feasibility",
    "analyse_motion",
    "analyse_problem",
    "require_feasible",
]
