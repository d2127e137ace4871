"""The 1.95 m / 110 kg stand at its least support: fddp's first stage converges.

Before the drives' armature (docs/model.md), Box-FDDP from the reference-posture guess with
Crocoddyl's quasi-static torques (which leave out the harness's force) stalled on this stand
and the second stage, from the torques that balance the harness too, converged. With the
drives' inertia the first stage converges (8 iterations) within Table I; the restart stays as
the safety net of a stall, which no wearer of the grid now reaches (docs/wearer.md, "The heavy
stand"). At this duration the analysis asks a longer one (the final posture is 26 mrad off,
limit 20): the last test plans it as the analysis asks.
"""

from __future__ import annotations

import numpy as np
import pytest
from wearer_grid import planned, problem_of, with_support

from solver.errors import JobCancelled
from solver.feasibility import analyse_problem
from solver.ocp import solve
from solver.ocp.fddp_backend import solve_fddp
from solver.ocp.progress import Progress
from solver.ocp.validation.actuator_checks import TABLE_I_CHECKS as TABLE_I

pytestmark = pytest.mark.slow


def _heavy_stand():
    coarse = problem_of(1.95, 110.0, "stand", coarse=True)
    least = analyse_problem(coarse).min_body_weight_support
    assert least == 0.26
    return with_support(coarse, least)


def test_the_heavy_stand_converges_within_table_i_from_the_first_stage() -> None:
    seen: list[Progress] = []
    trajectory = solve(_heavy_stand(), "fddp", on_iteration=seen.append)
    assert "stages" not in trajectory.stats.extra  # one stage: no restart
    assert trajectory.stats.converged
    # progress counts on, never backwards, within the budget; Crocoddyl reports the
    # iteration at which it stops converged too, which it does not count
    assert [p.iteration for p in seen] == list(range(1, trajectory.stats.iterations + 2))
    fractions = [p.fraction for p in seen]
    assert fractions == sorted(fractions) and fractions[-1] <= 1.0
    checks = trajectory.validation["checks"]
    assert {name: checks[name]["value"] for name in TABLE_I if not checks[name]["passed"]} == {}
    assert checks["actuator_force_violation"]["value"] == 0.0
    assert checks["solver_converged"]["passed"] and not checks["replay_fell"]["value"]
    # the warm-start path with the harness: from its own solution it is done at once
    xs = np.hstack([trajectory.q, trajectory.v])
    again = solve_fddp(_heavy_stand(), guess=(list(xs), list(trajectory.tau)))
    assert again.converged and again.iterations <= 2 and len(again.stages) == 1
    assert again.cost == pytest.approx(trajectory.stats.cost, rel=1e-6)


def test_a_cancel_stops_the_heavy_stand() -> None:
    seen: list[int] = []
    with pytest.raises(JobCancelled) as caught:
        solve_fddp(
            _heavy_stand(),
            on_iteration=lambda p: seen.append(p.iteration),
            should_cancel=lambda: len(seen) >= 5,
        )
    assert caught.value.iteration == 5 == seen[-1]


@pytest.mark.parametrize("backend", ["fddp", "casadi"])
def test_the_heavy_stand_at_its_least_duration_passes_validation(backend: str) -> None:
    """At 1.5 s this stand fails its final posture and the replay with both backends (the
    ankles at 100 % for 0.6 s); the analysis refuses it and asks a least duration, at which
    each backend's plan passes every check with no Table I excess. casadi's actuator rows
    settle within their rounds (with the force rows' first-order term; before it: 5.1 of
    exact excess after 3 rounds at 2.0 s)."""
    plan = planned(1.95, 110.0, "stand", coarse=True)
    assert plan.params.duration_s > 1.5 and analyse_problem(plan).feasible
    trajectory = solve(plan, backend)
    checks = trajectory.validation["checks"]
    assert [name for name, item in checks.items() if not item["passed"]] == []
    assert checks["actuator_force_violation"]["value"] == 0.0
    if backend == "casadi":
        assert trajectory.stats.extra["actuator_exact_excess"] <= 1e-4
