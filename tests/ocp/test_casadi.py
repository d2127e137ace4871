"""CasADi backend: hard constraints hold exactly where the fddp backend only penalises."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from solved import exo, problem, solved

from solver.errors import JobCancelled
from solver.native.straight_line import split_source
from solver.ocp import build_problem, parse_params
from solver.ocp.casadi_backend import solve_casadi
from solver.ocp.casadi_cache import (
    FunctionCache,
    generated_source,
    pending_writes,
    wait_for_background_compiles,
    write_pending,
)
from solver.ocp.casadi_stage import StageFunction, node_support_planes, support_planes
from solver.ocp.casadi_terms import SymbolicModel
from solver.ocp.casadi_violations import HARD_TOLERANCE
from solver.ocp.paper_cost import paper_cost, regularisation_cost
from solver.ocp.schedule import BOTH_FEET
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


@pytest.fixture(scope="module")
def sit_cache(tmp_path_factory) -> Path:
    """A cache folder holding the default sit's stage functions, saved and compiled."""
    return tmp_path_factory.mktemp("casadi-cache")


def test_cached_stage_functions_give_the_same_solution(sit_cache: Path) -> None:
    write_pending()  # what earlier tests' solves left, so that the counts below are this one's
    first = solve_casadi(problem("sit"), warm=solved("sit"), cache_dir=sit_cache)
    assert not list(sit_cache.glob("*.so"))  # a first use is not compiled
    # nor written in the solve's time: what it built waits in memory for write_pending
    assert not list(sit_cache.glob("*.casadi")) and pending_writes() == 4
    written = write_pending()
    assert written.files == 4 and pending_writes() == 0
    assert written.size_b == sum(path.stat().st_size for path in sit_cache.glob("*.casadi"))
    second = solve_casadi(problem("sit"), warm=solved("sit"), cache_dir=sit_cache)
    # stage, its Jacobian, its cost gradient, its Hessian; the last three compiled in the
    # background from the second solve (their second use) on, and loaded by the third
    assert len(list(sit_cache.glob("*.casadi"))) == 4
    wait_for_background_compiles(timeout_s=600.0)
    assert len(list(sit_cache.glob("*.so"))) == 3
    third = solve_casadi(problem("sit"), warm=solved("sit"), cache_dir=sit_cache)
    assert third.stats.extra["build_time_s"] < second.stats.extra["build_time_s"]
    np.testing.assert_allclose(second.q, first.q, atol=1e-9)
    np.testing.assert_allclose(third.q, second.q, atol=1e-7)  # compiled: rounds differently
    assert third.stats.extra["build_time_s"] < first.stats.extra["build_time_s"]
    # the compiled derivatives reach the optimum of CasADi's own evaluation (no cache)
    reference = solved("sit", "casadi")
    assert third.stats.iterations == reference.stats.iterations
    assert third.stats.cost == pytest.approx(reference.stats.cost, rel=1e-9)
    np.testing.assert_allclose(third.q, reference.q, atol=1e-7)
    np.testing.assert_allclose(third.tau, reference.tau, atol=1e-5)


def test_compiled_stage_derivatives_equal_casadi_s_on_random_inputs(sit_cache: Path) -> None:
    sit, warm = problem("sit"), solved("sit")
    stage = StageFunction(sit, SymbolicModel(sit.exo), BOTH_FEET, FunctionCache(sit_cache))
    requests = stage.requests()
    compiled = FunctionCache(sit_cache, compiled=True, first_use=True).many(requests)
    assert [f.class_name() for f in compiled] == ["External"] * 3
    sx = [FunctionCache(None).get(r.key, r.build) for r in requests]  # built again, in SX
    for function in sx:  # what gcc compiled at -O1 was cut, not the whole function
        assert split_source(generated_source(function)).functions == ("casadi_f0",), function.name()
    neutral_x = np.concatenate([pin.neutral(sit.exo.model), np.zeros(sit.exo.model.nv)])
    k = 20
    p = stage.parameters(
        stages(sit)[k],
        warm.q[k],
        warm.q[k + 1],
        warm.tau[k],
        neutral_x,
        node_support_planes(sit, stages(sit), k),
    )
    rng = np.random.default_rng(15)
    for _ in range(3):
        z0, z1 = 0.05 * rng.standard_normal(stage.nz), 0.05 * rng.standard_normal(stage.nz)
        u = np.concatenate([10 * rng.standard_normal(20), 100 * rng.standard_normal(12)])
        mu = rng.standard_normal(stage.function.size1_out(0))
        arguments = [[z0, z1, u, p], [z0, z1, u, p], [z0, z1, u, p, 0.03, mu]]
        for fast, reference, args in zip(compiled, sx, arguments, strict=True):
            for out_fast, out_ref in zip(fast.call(args), reference.call(args), strict=True):
                a, b = np.asarray(ca.densify(out_fast)), np.asarray(ca.densify(out_ref))
                assert np.all(np.isfinite(b))
                np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(b).max()))


def test_support_friction_cop_margin_and_load_reuse_the_stage_functions(tmp_path: Path) -> None:
    """A new support level, friction share, CoP margin (and with the support the load-scaled
    wrench weights) are parameters of the stage functions, not part of their key: the second
    problem loads the first one's functions and reaches the optimum of its own fresh build."""
    sit = problem("sit")

    def variant(**changes: float):
        return replace(sit, params=replace(sit.params, **changes))

    first = variant(body_weight_support=0.1, cop_margin_m=0.02, friction_share=0.5)
    second = variant(body_weight_support=0.3, cop_margin_m=0.035, friction_share=0.7)
    sym = SymbolicModel(sit.exo)
    stages_of = {
        name: StageFunction(p, sym, BOTH_FEET, FunctionCache(None))
        for name, p in (("none", sit), ("first", first), ("second", second))
    }
    assert stages_of["first"].key == stages_of["second"].key
    assert stages_of["none"].key != stages_of["first"].key  # no harness term at all
    assert np.all(stages_of["first"].constants() != stages_of["second"].constants())
    solve_casadi(first, warm=solved("sit"), cache_dir=tmp_path, compiled=False)
    write_pending()  # as a worker does once the job's result is stored
    saved = sorted(tmp_path.glob("*.casadi"))
    assert len(saved) == 4  # stage, Jacobian, gradient, Hessian
    reused = solve_casadi(second, warm=solved("sit"), cache_dir=tmp_path, compiled=False)
    assert sorted(tmp_path.glob("*.casadi")) == saved  # loaded, nothing built
    fresh = solve_casadi(second, warm=solved("sit"))  # built for this problem, no cache
    assert reused.stats.converged and fresh.stats.converged
    assert reused.stats.iterations == fresh.stats.iterations
    assert reused.stats.cost == pytest.approx(fresh.stats.cost, rel=1e-9)
    np.testing.assert_allclose(reused.q, fresh.q, atol=1e-9)
    np.testing.assert_allclose(reused.tau, fresh.tau, atol=1e-6)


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
