"""Smooth time profiles of the references: the phase blend and the swing-foot lift.

Both are C2 (zero velocity and zero acceleration at both ends), so the references a solver
tracks have no acceleration step at a phase switch: with the C1 blend 3 s^2 - 2 s^3 the
reference acceleration jumped by 6 / T^2 at every phase start, and the parabolic lift
4 h s (1 - s) left the floor at a finite speed 4 h / T, which showed as kinks in the joint
and actuator curves wherever a sole lifted or landed (issue 11).
"""

from __future__ import annotations

from numpy.typing import NDArray


def smooth_step(s: float | NDArray) -> float | NDArray:
    """Minimum-jerk blend 10 s^3 - 15 s^4 + 6 s^5 from 0 (s = 0) to 1 (s = 1).

    Zero first and second derivative at both ends (Flash & Hogan 1985, the minimum-jerk
    point-to-point profile).
    """
    return s**3 * (10.0 - 15.0 * s + 6.0 * s**2)


def lift_profile(s: float | NDArray) -> float | NDArray:
    """Swing-foot lift 64 s^3 (1 - s)^3: 0 at both ends with zero velocity and acceleration,
    1 at mid-swing (s = 0.5)."""
    return 64.0 * s**3 * (1.0 - s) ** 3
