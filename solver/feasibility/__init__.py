"""Feasibility of a motion for a wearer before any solve (docs/wearer.md).

``analyse_motion(exo, params)`` says whether the requested body-weight support suffices,
the least one that does and the actuator limit that binds; ``require_feasible(problem)``
raises :class:`~solver.errors.InsufficientSupport` where it does not.
"""

from solver.feasibility.analysis import (
    STATIC_FORCE_SHARE,
    Feasibility,
    analyse_motion,
    analyse_problem,
    require_feasible,
)

__all__ = [
    "STATIC_FORCE_SHARE",
    "Feasibility",
    "analyse_motion",
    "analyse_problem",
    "require_feasible",
]
