"""The load on each actuator along a motion, precomputed before the motion starts.

A :class:`LoadProfile` is time [s] -> the 20 actuator loads (N or Nm, Table I order): the
force each actuator must exert to carry out the motion, from inverse dynamics in actuation
space (``solver.hybrid``) with the trajectory's contact wrenches. The supervisor hands the
simulated robot the profile it computes; :func:`load_profile_from_trajectory` computes one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hardware.errors import ConfigError
from hardware.motion.setpoints import interval_forces
from solver.model import ExoModel, actuators
from solver.trajectory.trajectory import Trajectory


@dataclass(frozen=True)
class LoadProfile:
    """time_s (K,) increasing, from 0 at the motion's start; force (K, 20) in N or Nm."""

    time_s: np.ndarray
    force: np.ndarray

    def __post_init__(self) -> None:
        n = len(actuators())
        if self.time_s.ndim != 1 or self.force.shape != (self.time_s.size, n):
            raise ConfigError("load_profile", f"needs time (K,) and force (K, {n})")
        if self.time_s.size < 1 or np.any(np.diff(self.time_s) <= 0):
            raise ConfigError("load_profile", "time must be strictly increasing")
        if not (np.all(np.isfinite(self.time_s)) and np.all(np.isfinite(self.force))):
            raise ConfigError("load_profile", "time and force must be finite")

    @classmethod
    def constant(cls, force: np.ndarray) -> LoadProfile:
        """A load that does not change (e.g. gravity on a held posture)."""
        return cls(np.zeros(1), np.asarray(force, dtype=float).reshape(1, -1))

    def resampled(self, actuator: int, period_s: float) -> list[float]:
        """The load of one actuator at t = 0, T, 2T, .. to the profile's end (held after)."""
        t = np.arange(0.0, self.time_s[-1] + period_s / 2, period_s)
        return np.interp(t, self.time_s, self.force[:, actuator]).tolist()


def load_profile_from_trajectory(exo: ExoModel, traj: Trajectory) -> LoadProfile:
    """Actuator loads along a trajectory: u_k = P tau(q_k, v_k, a_k, contact wrenches_k)
    (the set-point table's feed-forward, ``hardware.motion.setpoints.interval_forces``) at
    every interval k, the last one held at the final node."""
    forces = interval_forces(exo, traj)
    return LoadProfile(traj.time_s - traj.time_s[0], np.vstack([forces, forces[-1:]]))
