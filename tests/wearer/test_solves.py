"""The solvers agree with the feasibility answer: a small sample solved (marked slow).

At its least support a motion solves and passes validation, Table I in actuator space and
the MuJoCo replay (with the wearer's masses and the harness) included; well below it, the
plan breaks Table I. fddp for the sample (cheap); casadi once, whose trajectory must have
no Table I violation at all.
"""

from __future__ import annotations

import pytest
from wearer_grid import problem_of, with_support

from solver.errors import SolverFailed
from solver.feasibility import analyse_problem, require_feasible
from solver.ocp import solve
from solver.trajectory import Trajectory

pytestmark = pytest.mark.slow

SAMPLE = ((1.95, 110.0, "stand"), (1.50, 45.0, "walk"))
TABLE_I = (
    "actuator_force_violation",
    "actuator_range_violation",
    "actuator_velocity_violation",
    "actuator_unresolved_knots",
)


def _least(height_m: float, mass_kg: float, kind: str) -> float:
    least = analyse_problem(
        problem_of(height_m, mass_kg, kind, coarse=True)
    ).min_body_weight_support
    assert least is not None
    return least


def _failed(trajectory: Trajectory) -> list[str]:
    checks = trajectory.validation["checks"]
    return sorted(name for name, item in checks.items() if not item["passed"])


@pytest.fixture(scope="module")
def heavy_stand_support() -> float:
    least = _least(1.95, 110.0, "stand")
    assert least > 0.1  # a 110 kg wearer needs the harness to stand up
    return least


@pytest.mark.parametrize("height_m, mass_kg, kind", SAMPLE)
def test_fddp_solves_at_the_least_support(height_m: float, mass_kg: float, kind: str) -> None:
    problem = with_support(
        problem_of(height_m, mass_kg, kind, coarse=True), _least(height_m, mass_kg, kind)
    )
    require_feasible(problem)
    trajectory = solve(problem, "fddp")
    assert _failed(trajectory) == [], trajectory.validation["checks"]


def test_well_below_the_least_support_the_plan_breaks_table_i(heavy_stand_support: float) -> None:
    problem = with_support(
        problem_of(1.95, 110.0, "stand", coarse=True), round(heavy_stand_support - 0.15, 2)
    )
    try:
        trajectory = solve(problem, "fddp")
    except SolverFailed:
        return  # diverged: no plan at all, as the refusal says
    assert set(_failed(trajectory)) & set(TABLE_I), trajectory.validation["checks"]


def test_casadi_plans_without_a_table_i_violation(heavy_stand_support: float) -> None:
    problem = with_support(problem_of(1.95, 110.0, "stand", coarse=True), heavy_stand_support)
    trajectory = solve(problem, "casadi")
    checks = trajectory.validation["checks"]
    assert all(checks[name]["passed"] for name in TABLE_I), {n: checks[n] for n in TABLE_I}
    assert _failed(trajectory) == [], checks
