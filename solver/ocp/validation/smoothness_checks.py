"""Smoothness checks: peak joint acceleration and jerk per joint group against the motion's
comfort limits (``<group>_max_acceleration``, ``<group>_max_jerk``; docs/ocp.md).

Acceleration a_k is the stored one (v_{k+1} - v_k) / dt; jerk is (a_{k+1} - a_k) / dt
between consecutive intervals (the motion starts and ends at rest; the onset a_0 / dt is not
counted). Units: rad/s^2 and rad/s^3, m/s^2 and m/s^3 for the knee stroke and the spine
translations.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from solver.model.joint_groups import JOINT_GROUPS, joint_group
from solver.ocp.validation.balance_checks import motion_params
from solver.trajectory.trajectory import Trajectory

# A hard bound met by IPOPT to its tolerance (1e-6) must not fail on rounding.
RELATIVE_TOLERANCE = 1e-5


def peak_per_group(traj: Trajectory, values: NDArray) -> dict[str, float]:
    """Largest |value| per joint group of a (samples, nv) array."""
    groups = np.array([joint_group(name) for name in traj.joint_names])
    return {group: float(np.abs(values[:, 6:][:, groups == group]).max()) for group in JOINT_GROUPS}


def joint_jerk(traj: Trajectory) -> NDArray[np.float64]:
    """(N-1, nv) jerk (a_{k+1} - a_k) / dt [rad/s^3 or m/s^3]."""
    return np.diff(traj.a, axis=0) / np.diff(traj.time_s)[1:, None]


def smoothness_checks(traj: Trajectory) -> dict[str, dict[str, Any]]:
    """``max_<group>_acceleration`` and ``max_<group>_jerk`` for spine, hip, knee, ankle."""
    params = motion_params(traj)
    checks = {}
    acceleration = peak_per_group(traj, traj.a)
    jerk = peak_per_group(traj, joint_jerk(traj))
    for group in JOINT_GROUPS:
        for name, value, limit in (
            ("acceleration", acceleration[group], params.max_acceleration(group)),
            ("jerk", jerk[group], params.max_jerk(group)),
        ):
            checks[f"max_{group}_{name}"] = {
                "value": value,
                "limit": limit,
                "passed": bool(value <= limit * (1.0 + RELATIVE_TOLERANCE)),
            }
    return checks
