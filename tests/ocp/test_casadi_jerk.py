"""The casadi jerk rows are the validation's jerk, row for row, with the motion's bounds."""

from __future__ import annotations

import numpy as np
from solved import problem

from solver.model.joint_groups import joint_group
from solver.ocp.casadi_jerk import GROUP, JerkRows
from solver.ocp.validation.smoothness_checks import joint_jerk
from solver.trajectory import SolverStats, Trajectory


def _trajectory_with(kind: str, v: np.ndarray) -> Trajectory:
    """A trajectory of ``problem(kind)``'s grid whose only meaningful array is v."""
    p = problem(kind)
    n, nq = p.knots, p.exo.model.nq
    return Trajectory(
        kind=p.kind,
        time_s=p.time_grid_s(),
        q=np.zeros((n + 1, nq)),
        v=v,
        a=np.diff(v, axis=0) / p.time_step_s,
        tau=np.zeros((n, 20)),
        contact_wrench=np.zeros((n, 2, 6)),
        in_contact=np.ones((n, 2), dtype=bool),
        phases=("p",) * n,
        sole_frames=("right_sole", "left_sole"),
        joint_names=p.exo.joint_names,
        params=p.params.to_dict(),
        targets={},
        model_identity=p.exo.identity,
        stats=SolverStats("casadi", True, 0, 0.0, 0.0, 0.0, {}),
    )


def test_rows_equal_the_validation_jerk_of_random_node_velocities() -> None:
    p = problem("sit")
    nv, n = p.exo.model.nv, p.knots
    rng = np.random.default_rng(3)
    z = rng.normal(size=(n + 1, 2 * nv))  # node k: (dq_k, v_k), stacked as vec(z)
    rows = JerkRows.of(p)
    jerk = np.asarray(rows.matrix @ z.ravel()).ravel().reshape(n - 1, nv - 6)
    expected = joint_jerk(_trajectory_with("sit", z[:, nv:]))[:, 6:]
    np.testing.assert_allclose(jerk, expected, rtol=1e-10, atol=1e-8)


def test_rows_carry_three_entries_each_and_the_group_bounds() -> None:
    p = problem("walk")
    rows = JerkRows.of(p)
    joints = len(p.exo.joint_names)
    assert rows.matrix.size1() == (p.knots - 1) * joints
    assert rows.matrix.nnz() == 3 * rows.matrix.size1()
    bound = [p.params.max_jerk(joint_group(name)) for name in p.exo.joint_names]
    np.testing.assert_array_equal(rows.upper[:joints], bound)
    np.testing.assert_array_equal(rows.lower, -rows.upper)
    assert set(rows.groups) == {GROUP} and len(rows.groups) == rows.matrix.size1()
    assert bound[p.exo.joint_names.index("right_knee")] == p.params.knee_max_jerk
