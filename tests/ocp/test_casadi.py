"""CasADi backend: hard constraints hold exactly where the fddp backend only penalises."""

from __future__ import annotations

import numpy as np
import pytest
from solved import exo, problem, solved

from solver.errors import JobCancelled
from solver.ocp import build_problem, parse_params
from solver.ocp.casadi_backend import solve_casadi
from solver.ocp.casadi_stage import support_planes
from solver.ocp.casadi_violations import HARD_TOLERANCE
from solver.ocp.paper_cost import paper_cost, regularisation_cost
from solver.ocp.stages import stages
from solver.ocp.validation import validate

pytestmark = pytest.mark.slow
HARD = ("joint_range_violation", "joint_velocity_violation", "torque_limit_violation")


@pytest.mark.parametrize("kind", ["sit", "walk"])
def test_casadi_solves_and_passes_validation(kind: str) -> None:
    trajectory = solved(kind, "casadi")
    assert trajectory.stats.converged, trajectory.stats.extra["status"]
    checks = trajectory.validation["checks"]
    failed = {n: c for n, c in checks.items() if not c["passed"]}
    assert not failed, failed
    for name in HARD:
        assert checks[name]["value"] <= 1e-7, name
    assert checks["contact_drift_m"]["value"] < 1e-8  # contacts held at position level
    assert checks["dynamics_residual"]["value"] < 1e-5
    assert max(trajectory.stats.extra["worst_violation"].values()) < 1e-6


def test_casadi_walk_keeps_the_com_in_the_support_polygon_at_every_node() -> None:
    checks = solved("walk", "casadi").validation["checks"]
    assert checks["min_com_support_margin_m"]["value"] > 0.0
    assert checks["right_sole_advance_error_m"]["value"] < 0.01
    assert checks["left_sole_advance_error_m"]["value"] < 0.01


@pytest.mark.parametrize("kind", ["sit", "walk"])
def test_casadi_objective_is_the_paper_cost_plus_load_split_and_smoothness(kind: str) -> None:
    t = solved(kind, "casadi")
    recomputed = paper_cost(problem(kind), t.q, t.v, t.tau) + regularisation_cost(
        problem(kind), t.q, t.a, t.contact_wrench, t.in_contact
    )
    assert t.stats.cost == pytest.approx(recomputed, rel=1e-7)


def test_support_planes_contain_the_stance_sole_centre() -> None:
    walk = problem("walk")
    for stage in stages(walk):
        planes = support_planes(walk, stage)
        used = np.any(planes[:, :2] != 0.0, axis=1)
        centre = np.mean([stage.phase.soles[n].translation[:2] for n in stage.contacts], axis=0)
        assert np.all(planes[used, :2] @ centre <= planes[used, 2] + 1e-12)


def test_casadi_cancel() -> None:
    with pytest.raises(JobCancelled):
        solve_casadi(problem("sit"), warm=solved("sit"), should_cancel=lambda: True)


def test_exo_identity_is_kept() -> None:
    assert solved("sit", "casadi").model_identity == exo().identity


def test_cached_stage_functions_give_the_same_solution(tmp_path) -> None:
    first = solve_casadi(problem("sit"), warm=solved("sit"), cache_dir=tmp_path)
    second = solve_casadi(problem("sit"), warm=solved("sit"), cache_dir=tmp_path)
    assert len(list(tmp_path.glob("*.casadi"))) == 3  # stage, its Jacobian, its Hessian
    np.testing.assert_allclose(second.q, first.q, atol=1e-9)
    assert second.stats.extra["build_time_s"] < first.stats.extra["build_time_s"]


def test_a_lowered_jerk_bound_is_held_to_the_ipopt_tolerance() -> None:
    default = solved("sit", "casadi").validation["checks"]["max_hip_jerk"]["value"]
    bound = 1.0  # rad/s^3, the least the parameters allow; the default sit needs more
    assert default > 1.3 * bound
    lowered = build_problem(exo(), parse_params("sit", {"hip_max_jerk": bound}))
    raw = solve_casadi(lowered, warm=solved("sit"))
    trajectory = raw.with_validation(validate(exo(), raw))
    assert trajectory.stats.converged, trajectory.stats.extra["status"]
    check = trajectory.validation["checks"]["max_hip_jerk"]
    assert check["limit"] == bound and check["passed"]
    assert bound - 1e-3 <= check["value"] <= bound + 1e-6  # active, and held
    assert trajectory.stats.extra["worst_violation"]["joint jerk"] <= HARD_TOLERANCE
    failed = [n for n, c in trajectory.validation["checks"].items() if not c["passed"]]
    assert not failed, failed
