"""The one trajectory type every backend returns, the file stores and validation reads."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class SolverStats:
    """How a trajectory was obtained.

    backend: "fddp" or "casadi"; converged: the solver's own convergence flag; iterations:
    solver iterations; solve_time_s: wall time of the solve in [s]; cost: the backend's
    objective at the solution; paper_cost: eq. (6) evaluated on the solution by
    ``solver.ocp.paper_cost`` (comparable across backends); extra: backend specifics.
    """

    backend: str
    converged: bool
    iterations: int
    solve_time_s: float
    cost: float
    paper_cost: float
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready mapping."""
        return {
            "backend": self.backend,
            "converged": self.converged,
            "iterations": self.iterations,
            "solve_time_s": self.solve_time_s,
            "cost": self.cost,
            "paper_cost": self.paper_cost,
            "extra": self.extra,
        }

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> SolverStats:
        """Inverse of :meth:`to_dict`."""
        return cls(**values)


@dataclass(frozen=True)
class Trajectory:
    """A motion on the shooting grid: N intervals, N + 1 nodes.

    time_s (N+1) [s]; q (N+1, nq) with the free-flyer base first (m, quaternion xyzw) then
    joints in [m] or [rad]; v (N+1, nv) in [m/s] / [rad/s] (base twist in the base frame);
    a (N, nv) accelerations over each interval (a_k = (v_{k+1} - v_k) / dt); tau (N, 20)
    joint forces [N] / torques [Nm]; contact_wrench (N, n_soles, 6): wrench of the floor on
    each sole at the sole centre, world-aligned axes, [fx, fy, fz] in [N] and
    [mx, my, mz] in [Nm], zero when not in contact; in_contact (N, n_soles) bool;
    phases: phase label of each interval; sole_frames: the soles in ``contact_wrench``
    order; joint_names: the 20 joints of ``tau``.

    kind, params, targets, model_identity, stats and validation describe where it came from
    and what it must satisfy (JSON-ready dicts).
    """

    kind: str
    time_s: NDArray[np.float64]
    q: NDArray[np.float64]
    v: NDArray[np.float64]
    a: NDArray[np.float64]
    tau: NDArray[np.float64]
    contact_wrench: NDArray[np.float64]
    in_contact: NDArray[np.bool_]
    phases: tuple[str, ...]
    sole_frames: tuple[str, ...]
    joint_names: tuple[str, ...]
    params: dict[str, Any]
    targets: dict[str, Any]
    model_identity: str
    stats: SolverStats
    validation: dict[str, Any] | None = None

    ARRAYS = ("time_s", "q", "v", "a", "tau", "contact_wrench", "in_contact")

    @property
    def knots(self) -> int:
        """Number of intervals N."""
        return int(self.a.shape[0])

    @property
    def time_step_s(self) -> float:
        """Shooting interval in [s]."""
        return float(self.time_s[1] - self.time_s[0])

    def with_validation(self, validation: dict[str, Any]) -> Trajectory:
        """A copy carrying a validation report."""
        return replace(self, validation=validation)

    def joint_positions(self, name: str) -> NDArray[np.float64]:
        """Position history (N+1) of one independent joint, in [m] or [rad]."""
        return self.q[:, 7 + self.joint_names.index(name)]

    def same_as(self, other: Trajectory) -> bool:
        """Exact equality of every array and every metadata field."""
        if any(
            not np.array_equal(getattr(self, name), getattr(other, name))
            or getattr(self, name).dtype != getattr(other, name).dtype
            for name in self.ARRAYS
        ):
            return False
        return (
            self.kind,
            self.phases,
            self.sole_frames,
            self.joint_names,
            self.params,
            self.targets,
            self.model_identity,
            self.stats,
            self.validation,
        ) == (
            other.kind,
            other.phases,
            other.sole_frames,
            other.joint_names,
            other.params,
            other.targets,
            other.model_identity,
            other.stats,
            other.validation,
        )
