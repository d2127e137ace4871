"""The coarse-to-fine start of the fddp walk (solver.ocp.fddp_coarse)."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from solved import exo, problem, solved

from solver.ocp import build_problem, solve
from solver.ocp.fddp_backend import COARSE_LEVEL_SHARE, COARSE_STOP_THRESHOLD, solve_fddp
from solver.ocp.fddp_coarse import coarse_factors, coarse_problem, refine
from solver.ocp.fddp_guess import reference_start
from solver.ocp.fddp_models import CONTACT_GAINS, build_shooting_problem
from solver.ocp.fddp_run import STOP_THRESHOLD, ProgressCallback, solve_stage
from solver.ocp.problem import _swing_reference
from solver.ocp.stages import stages

# The default walk from the reference-posture guess alone (docs/ocp.md): 35 iterations of
# its 184 knots since the drives' armature (51 before).
REFERENCE_KNOT_ITERATIONS = 35 * 184


def test_the_coarse_walk_samples_the_fine_one_every_factor_knots() -> None:
    fine = problem("walk")
    coarse = coarse_problem(fine, 4)
    assert coarse.time_step_s == pytest.approx(4 * fine.time_step_s)
    assert fine.time_step_s == pytest.approx(0.05)  # the fine problem's parameters untouched
    assert coarse.knots * 4 == fine.knots
    for f, c in zip(fine.phases, coarse.phases, strict=True):
        assert c.spec.knots * 4 == f.spec.knots and c.spec.contacts == f.spec.contacts
        assert np.array_equal(c.posture_target, f.posture_target)
        if f.swing_reference_m is None:
            assert c.swing_reference_m is None
        else:  # the swing path built afresh at the coarse knot count: the same path
            end = f.swing_reference_m[-1]
            start = end - np.array([fine.params.step_length_m, 0.0, 0.0])
            path = _swing_reference(start, end, fine.params.step_height_m, c.spec.knots)
            np.testing.assert_allclose(c.swing_reference_m, path, rtol=0.0, atol=1e-12)
    # running terms are weighted by the coarse step: the same motion, a quarter of the knots
    assert len(stages(coarse)) == coarse.knots


def test_refine_keeps_the_coarse_nodes_and_holds_each_control() -> None:
    p = problem("walk")
    model = exo().model
    rng = np.random.default_rng(0)
    xs = [
        np.concatenate(
            [
                pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq)),
                rng.normal(size=model.nv),
            ]
        )
        for _ in range(4)
    ]
    us = [rng.normal(size=model.nv - 6) for _ in range(3)]
    fine_xs, fine_us = refine(p, xs, us, 2)
    assert len(fine_xs) == 7 and len(fine_us) == 6
    for k in range(4):
        assert np.allclose(fine_xs[2 * k], xs[k], atol=1e-12)
    for k in range(3):
        assert np.array_equal(fine_us[2 * k], us[k]) and np.array_equal(fine_us[2 * k + 1], us[k])
        mid = pin.interpolate(model, xs[k][: model.nq], xs[k + 1][: model.nq], 0.5)
        assert np.allclose(fine_xs[2 * k + 1][: model.nq], mid, atol=1e-12)
        assert np.allclose(fine_xs[2 * k + 1][model.nq :], 0.5 * (xs[k] + xs[k + 1])[model.nq :])


def test_only_walks_whose_phases_divide_are_solved_coarse_to_fine() -> None:
    assert coarse_factors(problem("walk")) == (4, 2)
    assert coarse_factors(problem("sit")) == () and coarse_factors(problem("stand")) == ()
    # 0.85 s of swing is 17 knots of 0.05 s: no coarse level divides it
    odd = build_problem(exo(), replace(problem("walk").params, swing_duration_s=0.85))
    assert coarse_factors(odd) == ()
    # 0.4 s of swing is 8 knots: 2 of 0.2 s is below the least phase, 4 of 0.1 s is not
    short = build_problem(exo(), replace(problem("walk").params, swing_duration_s=0.4))
    assert coarse_factors(short) == (2,)


def test_the_default_walk_is_solved_coarse_to_fine_in_fewer_knot_iterations() -> None:
    trajectory = solved("walk")
    extra = trajectory.stats.extra
    runs = extra["stages"]
    assert [run["guess"] for run in runs] == [
        "coarse, 4 x the time step",
        "coarse, 2 x the time step",
        "coarse-to-fine",
    ]
    assert [run["knots"] for run in runs] == [46, 92, 184] and all(r["converged"] for r in runs)
    assert extra["knot_iterations"] == sum(run["iterations"] * run["knots"] for run in runs)
    assert trajectory.stats.iterations == sum(run["iterations"] for run in runs)
    # the solve's time holds its stages' and the fine problem's build before them
    assert trajectory.stats.solve_time_s > sum(run["solve_time_s"] for run in runs)
    assert extra["knot_iterations"] < REFERENCE_KNOT_ITERATIONS
    assert trajectory.validation["passed"]


def test_a_coarse_chain_that_fails_leaves_the_reference_solve_its_own_budget() -> None:
    # a budget of 46: the default walk's 4 x level needs about 27 iterations, more than its
    # share of 23, and its reference solve about 35 (before the drives' armature a 0.2 m
    # step's 4 x level took 175 of 200: docs/ocp.md, "The drives' inertia")
    budget = 46
    walk = build_problem(exo(), problem("walk").params)
    fractions: list[float] = []
    iterations: list[int] = []

    def report(progress) -> None:
        fractions.append(progress.fraction)
        iterations.append(progress.iteration)

    solution = solve_fddp(walk, on_iteration=report, max_iterations=budget)
    guesses = [stage.guess for stage in solution.stages]
    assert guesses[0] == "coarse, 4 x the time step" and "reference" in guesses
    assert solution.stages[0].iterations <= COARSE_LEVEL_SHARE * budget
    assert not solution.stages[0].converged
    reference = next(s for s in solution.stages if s.guess == "reference")
    # a coarse level stops at its own threshold, the solve that is returned at the fine one
    assert solution.stages[0].solver.th_stop == COARSE_STOP_THRESHOLD > STOP_THRESHOLD
    assert reference.solver.th_stop == STOP_THRESHOLD
    assert solution.converged and reference.converged and reference.iterations > 0
    # progress: iteration numbers count on, the fraction never falls and stays within 1
    assert iterations == sorted(iterations) and len(set(iterations)) == len(iterations)
    assert all(b >= a for a, b in itertools.pairwise(fractions)) and fractions[-1] <= 1.0


def test_a_supported_walk_is_solved_coarse_to_fine_from_the_harness_statics() -> None:
    """With body-weight support the 4 x level starts from the torques that balance the
    harness's force too: before the drives' armature, from Crocoddyl's (which leave it out)
    this one-step walk at 0.4 stalled there for its 100 iterations and fell back to 50 fine
    ones; since, that level takes 15 iterations from Crocoddyl's and 12 from the harness's
    statics to the fine stop threshold, 12 and 11 to the coarse one (docs/ocp.md, "Walks
    with body-weight support")."""
    params = replace(problem("walk").params, steps=1, body_weight_support=0.4)
    walk = build_problem(exo(), params)
    trajectory = solve(walk, "fddp")
    runs = trajectory.stats.extra["stages"]
    coarse = coarse_problem(walk, 4)

    def level(harness_statics: bool, stop_threshold: float) -> int:
        gains = CONTACT_GAINS / np.array([16, 4])
        shooting, coarse_stages = build_shooting_problem(coarse, gains)
        start = reference_start(coarse, shooting, coarse_stages, harness_statics)
        callback = ProgressCallback(None, None, 100)
        run = solve_stage(shooting, callback, start, 100, "-", stop_threshold=stop_threshold)
        return run.iterations

    # the chain's 4 x level is the one from the harness's statics
    assert runs[0]["iterations"] == level(True, COARSE_STOP_THRESHOLD)
    # and that start takes fewer iterations than Crocoddyl's, solved as far
    assert level(True, STOP_THRESHOLD) < level(False, STOP_THRESHOLD)
    assert [run["guess"] for run in runs] == [
        "coarse, 4 x the time step",
        "coarse, 2 x the time step",
        "coarse-to-fine",
    ]
    assert all(run["converged"] for run in runs)
    assert runs[0]["iterations"] < COARSE_LEVEL_SHARE * 200
    assert trajectory.validation["passed"], {
        name: check
        for name, check in trajectory.validation["checks"].items()
        if not check["passed"]
    }
