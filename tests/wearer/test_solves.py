"""The feasibility answer and the solver agree: a property test on a small seeded sample.

For a sampled wearer (stature 1.50-1.95 m, body mass 45-110 kg: the grid's span) and
motion, at the least body-weight support of :mod:`solver.feasibility` the fddp solve has
no Table I excess in actuator space (the validation's four actuator checks: forces by the
full hybrid model's actuation-space inverse dynamics with the harness, strokes, speeds,
resolved knots), and one support step less is refused with an ``Infeasible`` naming the
actuator that binds. fddp on the coarse motions of ``wearer_grid.COARSE`` (dt 0.05 s, a
one-step walk) keeps the sample within about a minute; the casadi backend's zero share is
measured over the grid by bench/actuator_violations.py (one casadi walk takes minutes).
The analysis is conservative, not tight (docs/wearer.md, "Left open"), so the property
checks the solver at the least support, not that it fails below it.
"""

from __future__ import annotations

import pytest
from hypothesis import Phase, given, settings
from hypothesis import strategies as st
from wearer_grid import planned, problem_of, with_support

from solver.errors import Infeasible, InsufficientSupport
from solver.feasibility import analyse_problem, require_feasible
from solver.feasibility.analysis import SUPPORT_STEP
from solver.model import actuators
from solver.ocp import solve
from solver.ocp.validation.actuator_checks import TABLE_I_CHECKS as TABLE_I
from solver.trajectory import Trajectory

pytestmark = pytest.mark.slow

# Statures every 5 cm and masses every 5 kg over the grid's span: a sampled wearer is one a
# clinic registers, and repeated draws share their built model (wearer_grid's caches).
STATURES_M = st.sampled_from([round(1.50 + 0.05 * i, 2) for i in range(10)])
MASSES_KG = st.sampled_from([45.0 + 5.0 * i for i in range(14)])
# derandomize: the same sample on every run (a seeded sample, not a fresh one per CI run);
# no shrinking, which would re-solve for minutes after a failure.
SAMPLE = settings(deadline=None, derandomize=True, phases=(Phase.explicit, Phase.generate))


def _agree(height_m: float, mass_kg: float, kind: str) -> Trajectory:
    """The property for one wearer and motion (see the module docstring); the solve."""
    problem = problem_of(height_m, mass_kg, kind, coarse=True)
    least = analyse_problem(problem).min_body_weight_support
    assert least is not None, f"{kind} for {height_m} m, {mass_kg} kg out of reach"
    plan = planned(height_m, mass_kg, kind, coarse=True)  # at the least duration if too fast
    at_least = analyse_problem(plan)
    assert at_least.feasible
    if least > 0.0:
        name = at_least.limiting.split(" ")[0]
        assert name in {spec.name for spec in actuators()}, at_least.limiting
        with pytest.raises(InsufficientSupport) as refused:
            require_feasible(with_support(problem, round(least - SUPPORT_STEP, 2)))
        assert isinstance(refused.value, Infeasible)
        assert refused.value.limit == at_least.limiting and name in str(refused.value)
        assert refused.value.required == least
    trajectory = solve(plan, "fddp")
    checks = trajectory.validation["checks"]
    excess = {name: checks[name] for name in TABLE_I if not checks[name]["passed"]}
    assert excess == {}, f"{kind}, {height_m} m, {mass_kg} kg at {least}: {excess}"
    return trajectory


@settings(SAMPLE, max_examples=3)
@given(height_m=STATURES_M, mass_kg=MASSES_KG, kind=st.sampled_from(["sit", "stand"]))
def test_sit_and_stand_solve_within_table_i_at_the_least_support(
    height_m: float, mass_kg: float, kind: str
) -> None:
    _agree(height_m, mass_kg, kind)


@settings(SAMPLE, max_examples=1)
@given(height_m=STATURES_M, mass_kg=MASSES_KG)
def test_a_walk_solves_within_table_i_at_the_least_support(height_m: float, mass_kg: float) -> None:
    trajectory = _agree(height_m, mass_kg, "walk")
    # The whole validation too (the MuJoCo replay with the wearer and the harness included).
    checks = trajectory.validation["checks"]
    assert [name for name, item in checks.items() if not item["passed"]] == [], checks
