"""Joint jerk bounds of the casadi transcription: linear rows with a constant Jacobian.

The validation's jerk (``solver.ocp.validation.smoothness_checks.joint_jerk``) is
j_m = (a_{m+1} - a_m) / dt for m = 0..N-2, with a_k = (v_{k+1} - v_k) / dt, i.e.

    j_m = (v_{m+2} - 2 v_{m+1} + v_m) / dt^2      (20 independent joints, m = 0..N-2)

bounded per joint group by ``MotionLimits.<group>_max_jerk``. It couples three nodes, so it
is outside the per-interval stage functions; it is linear in the node velocities, so the rows
are D x with one constant sparse D (three entries per row), nothing in the Lagrangian
Hessian. The knee group is measured, by the check and here, on the tree abstraction's knee
joint, which *is* the knee actuator's stroke (a prismatic joint, Table I and Table II give
it the same range): no linearisation is needed.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from solver.model.joint_groups import joint_group
from solver.ocp.problem import Problem

GROUP = "joint jerk"


@dataclass(frozen=True)
class JerkRows:
    """The (N-1) x 20 jerk rows of a problem, in the layout of the transcription's x.

    matrix: D (rows x nodes' variables, constant, sparse); lower, upper: the bounds [rad/s^3 or
    m/s^3] of each row (row 20 m + j: node pair m, joint j).
    """

    matrix: ca.DM
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]

    @classmethod
    def of(cls, problem: Problem) -> JerkRows:
        """Rows of ``problem`` on the stacked nodes vec(z_0..z_N), z_k = (dq_k, v_k), which
        open the transcription's variable vector (so D's columns are x's)."""
        nv, n, dt = problem.exo.model.nv, problem.knots, problem.time_step_s
        joints, pairs = nv - 6, max(n - 1, 0)
        rows = np.arange(pairs * joints)
        node, joint = np.divmod(rows, joints)
        columns = np.concatenate([(node + i) * 2 * nv + nv + 6 + joint for i in range(3)])
        values = np.repeat(np.array([1.0, -2.0, 1.0]) / dt**2, len(rows))
        entries = (np.tile(rows, 3).tolist(), columns.tolist(), values.tolist())
        matrix = ca.DM.triplet(*entries, len(rows), 2 * nv * (n + 1))
        params = problem.params
        bound = np.array([params.max_jerk(joint_group(name)) for name in problem.exo.joint_names])
        upper = np.tile(bound, pairs)
        return cls(matrix, -upper, upper)

    @property
    def groups(self) -> list[str]:
        """Row group names (for the per-group worst violation)."""
        return [GROUP] * self.matrix.size1()

    def triplets(self) -> tuple[NDArray, NDArray, NDArray]:
        """(rows, columns, values) of D's nonzeros, in D's own order."""
        rows, columns = self.matrix.sparsity().get_triplet()
        return np.asarray(rows), np.asarray(columns), np.asarray(self.matrix.nonzeros())
