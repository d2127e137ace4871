"""Hard-constraint violations of a casadi solution, per named constraint group.

IPOPT's own constraint-violation stops (default 1e-4, "acceptable" 1e-2) are tightened to
HARD_TOLERANCE in ``casadi_backend.IPOPT_OPTIONS``, and the returned point is checked against
it again here, so a solution that breaks a hard constraint is never kept.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from solver.errors import SolverFailed

HARD_TOLERANCE = 1e-6  # in each group's unit: m, rad, m/s, rad/s, N, Nm


def worst_violations(
    groups: list[str], values: NDArray, lower: NDArray, upper: NDArray
) -> dict[str, float]:
    """Largest bound or constraint violation per named group."""
    excess = np.maximum(np.maximum(lower - values, values - upper), 0.0)
    worst: dict[str, float] = {}
    for group, value in zip(groups, excess, strict=True):
        worst[group] = max(worst.get(group, 0.0), float(value))
    return worst


def check_hard_constraints(worst: dict[str, float], status: str) -> None:
    """Raise SolverFailed naming the constraint group whose worst violation exceeds
    HARD_TOLERANCE (in the group's unit: m, rad, N, ...) at IPOPT's returned point."""
    group = max(worst, key=worst.get)
    if worst[group] > HARD_TOLERANCE:
        raise SolverFailed(
            "casadi",
            f"IPOPT returned {status} with {group!r} violated by "
            f"{worst[group]:.3g} (tolerance {HARD_TOLERANCE:g})",
        )
