"""The solvers agree with the feasibility answer: a small sample solved (marked slow).

At its least support a motion solves and passes validation, Table I in actuator space and
the MuJoCo replay (with the wearer's masses and the harness) included: fddp for the sample
(cheap). The casadi backend's zero-violation property is measured by
bench/actuator_violations.py, not here: one casadi walk with the actuator rows did not end
within 40 min on a loaded 2-core machine (a heavy sit took 185 s), beyond the suite's time.
(Below the least support the analysis is conservative: at 0.15
under it fddp still planned the one-step walk without a Table I excess, docs/wearer.md.)
"""

from __future__ import annotations

import pytest
from wearer_grid import problem_of, with_support

from solver.feasibility import analyse_problem, require_feasible
from solver.ocp import solve
from solver.ocp.problem import Problem
from solver.trajectory import Trajectory

pytestmark = pytest.mark.slow

TABLE_I = (
    "actuator_force_violation",
    "actuator_range_violation",
    "actuator_velocity_violation",
    "actuator_unresolved_knots",
)


def _least(problem: Problem) -> float:
    least = analyse_problem(problem).min_body_weight_support
    assert least is not None
    return least


def _failed(trajectory: Trajectory) -> list[str]:
    checks = trajectory.validation["checks"]
    return sorted(name for name, item in checks.items() if not item["passed"])


@pytest.fixture(scope="module")
def light_walk() -> tuple[Problem, Trajectory]:
    """One step of a 1.50 m, 45 kg wearer at the least support, solved by fddp."""
    bare = problem_of(1.50, 45.0, "walk", coarse=True)
    problem = with_support(bare, _least(bare))
    require_feasible(problem)
    return problem, solve(problem, "fddp")


def test_a_walk_needs_support_even_for_the_lightest_wearer(light_walk) -> None:
    problem, _ = light_walk
    assert problem.params.body_weight_support >= 0.15


def test_fddp_solves_at_the_least_support(light_walk) -> None:
    _, trajectory = light_walk
    assert _failed(trajectory) == [], trajectory.validation["checks"]


def test_sit_solves_for_the_heaviest_wearer_at_its_least_support() -> None:
    bare = problem_of(1.95, 110.0, "sit")
    least = _least(bare)
    assert least > 0.0  # 110 kg on the spine's Stewart actuators needs the trunk vest
    trajectory = solve(with_support(bare, least), "fddp")
    checks = trajectory.validation["checks"]
    assert all(checks[name]["passed"] for name in TABLE_I), {n: checks[n] for n in TABLE_I}
