"""Warm starts from solved neighbours (solver.ocp.fddp_library, solver.ocp.fddp_transfer)."""

from __future__ import annotations

import itertools
import json
import logging
from dataclasses import replace
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from solved import exo, problem, solved

import solver.ocp.fddp_backend as fddp_backend
import solver.ocp.fddp_transfer as fddp_transfer
from solver.ocp import build_problem, solve
from solver.ocp.fddp_backend import solve_fddp
from solver.ocp.fddp_library import (
    START_NEIGHBOURHOOD,
    InvalidLibraryFile,
    SolutionLibrary,
    SolvedMotion,
)
from solver.ocp.fddp_transfer import TransferFailed, transfer
from solver.ocp.stages import sole_placements, stages

# the default walk's cold solve (coarse-to-fine): 76 + 23 + 11 iterations, 7,636 knot-iterations
COLD_KNOT_ITERATIONS = 7636
SAME_COST = 1e-6  # relative: the same solution as the cold solve


@cache
def neighbour() -> SolvedMotion:
    """The default walk at a 0.09 m step (0.10 m by default), solved cold."""
    walk = build_problem(exo(), replace(problem("walk").params, step_length_m=0.09))
    solution = solve_fddp(walk)
    assert solution.converged
    return SolvedMotion.of(walk, solution.xs, solution.us, solution.cost)


def test_a_solution_round_trips_through_its_file(tmp_path: Path) -> None:
    stored = neighbour()
    SolutionLibrary([stored]).save(tmp_path / "library")
    (loaded,) = SolutionLibrary.load(tmp_path / "library").solutions
    assert loaded.schedule == stored.schedule and loaded.params == stored.params
    assert loaded.cost == stored.cost and loaded.model_identity == stored.model_identity
    for name in ("x0", "xs", "us", "swing_targets_m"):
        np.testing.assert_array_equal(getattr(loaded, name), getattr(stored, name))


def test_a_file_of_another_version_or_format_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "solution.npz"
    neighbour().save(path)
    with np.load(path) as data:
        arrays = {name: data[name] for name in data.files}
    meta = json.loads(str(arrays["meta"]))
    np.savez(path, **{**arrays, "meta": np.array(json.dumps({**meta, "version": 99}))})
    with pytest.raises(InvalidLibraryFile, match="version 99, 1 expected"):
        SolvedMotion.load(path)
    path.write_bytes(b"not a npz file")
    with pytest.raises(InvalidLibraryFile, match=r"solution\.npz"):
        SolvedMotion.load(path)


def test_a_record_must_fit_its_problem() -> None:
    stored = neighbour()
    with pytest.raises(ValueError, match=r"\(185, 53\)"):
        SolvedMotion.of(problem("walk"), stored.xs[:-1], stored.us, stored.cost)


def test_the_nearest_compatible_solution_is_chosen() -> None:
    walk, stored = problem("walk"), neighbour()
    assert SolutionLibrary().nearest(walk) is None
    farther = replace(stored, params={**stored.params, "step_length_m": 0.12})
    other_model = replace(stored, model_identity="another wearer")
    other_schedule = replace(stored, schedule=stored.schedule[:-1])
    far_start = replace(stored, x0=stored.x0 + 1.5 * START_NEIGHBOURHOOD)
    other_choice = replace(stored, params={**stored.params, "first_foot": "right"})
    library = SolutionLibrary([farther, other_model, other_schedule, far_start, other_choice])
    assert library.nearest(walk) is farther
    library.add(stored)
    assert library.nearest(walk) is stored  # 0.09 m is nearer to 0.10 m than 0.12 m
    assert stored.distance(walk) == pytest.approx(0.01 / 0.10)
    assert SolutionLibrary([other_model, other_schedule, far_start]).nearest(walk) is None
    # a start nearby is compatible, its offset weighed against the neighbourhood's size
    near_start = replace(stored, x0=stored.x0 + 0.5 * START_NEIGHBOURHOOD)
    assert near_start.compatible(walk) and not far_start.compatible(walk)
    assert near_start.distance(walk) == pytest.approx(0.01 / 0.10 + 0.5)
    assert SolutionLibrary([near_start, stored]).nearest(walk) is stored


def test_a_walk_from_the_measured_pose_starts_from_the_stored_standing_walk() -> None:
    """The console plans a walk from the pose the robot holds after a stand: the stand's
    end, 6.7 mrad off the standing posture (plus the tracking error). Its start is not the
    stored walk's, yet that walk seeds it (cold it takes 147 iterations), and the solve lands
    on the cold solve's solution."""
    walk = problem("walk")
    joints = solved("stand").q[-1][7:]
    params = replace(walk.params, start="measured", start_joints_rad=tuple(joints))
    measured = build_problem(exo(), params)
    stored = SolvedMotion.of_trajectory(walk, solved("walk"))
    assert 1e-3 < stored.start_offset(measured) < START_NEIGHBOURHOOD
    trajectory = solve(measured, "fddp", fddp_library=SolutionLibrary([stored]))
    stats = trajectory.stats
    assert stats.extra["start"] == "solved neighbour" and stats.iterations < 20
    assert trajectory.validation["passed"]  # MuJoCo replay included
    np.testing.assert_array_equal(trajectory.q[0], measured.x0[: exo().model.nq])
    cold = solve_fddp(measured)
    assert cold.stages[0].guess == "coarse, 4 x the time step" and cold.converged
    assert abs(stats.cost - cold.cost) <= SAME_COST * cold.cost


def test_transfer_puts_every_state_on_the_new_soles() -> None:
    walk, stored = problem("walk"), neighbour()
    xs, us = transfer(walk, stored)
    model = exo().model
    data = model.createData()
    np.testing.assert_array_equal(xs[0], walk.x0)
    assert all(np.array_equal(u, v) for u, v in zip(us, stored.us, strict=True))
    problem_stages = stages(walk)
    moved = 0.0
    for k, x in enumerate(xs[1:], start=1):
        stage = problem_stages[min(k, walk.knots - 1)]
        q, v = x[: model.nq], x[model.nq :]
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for name, placement in sole_placements(stage).items():
            frame = exo().frame_id(name)
            error = pin.log6(placement.actInv(data.oMf[frame])).vector
            assert np.max(np.abs(error)) < 1e-9, (k, name)
            jacobian = pin.getFrameJacobian(model, data, frame, pin.LOCAL_WORLD_ALIGNED)
            assert np.max(np.abs(jacobian @ v)) < 1e-9, (k, name)
        moved = max(moved, float(np.max(np.abs(q - stored.xs[k][: model.nq]))))
    # the soles moved: the last landing lies 2 x 0.01 m further on
    assert moved > 0.005


def test_an_incompatible_or_unreachable_solution_is_not_moved(monkeypatch) -> None:
    walk, stored = problem("walk"), neighbour()
    with pytest.raises(TransferFailed, match="not the same motion"):
        transfer(walk, replace(stored, schedule=stored.schedule[:-1]))
    monkeypatch.setattr(fddp_transfer, "TRANSFER_MAX_STEPS", 0)
    with pytest.raises(TransferFailed, match="knot 1: sole residual"):
        transfer(walk, stored)


def test_a_solved_neighbour_seeds_the_default_walk() -> None:
    walk = problem("walk")
    trajectory = solve(walk, "fddp", fddp_library=SolutionLibrary([neighbour()]))
    stats = trajectory.stats
    assert stats.converged and "stages" not in stats.extra  # one stage, from the neighbour
    assert stats.extra["start"] == "solved neighbour" and stats.iterations < 20  # cold: 110
    assert stats.extra["knot_iterations"] < COLD_KNOT_ITERATIONS / 2
    cold = solved("walk").stats.cost
    assert abs(stats.cost - cold) <= SAME_COST * cold
    assert trajectory.validation["passed"]  # MuJoCo replay included


def test_a_neighbour_solve_that_fails_falls_back_to_the_cold_chain(monkeypatch) -> None:
    monkeypatch.setattr(fddp_backend, "NEIGHBOUR_SHARE", 1 / 200)  # one iteration
    fractions: list[float] = []
    iterations: list[int] = []

    def report(progress) -> None:
        fractions.append(progress.fraction)
        iterations.append(progress.iteration)

    solution = solve_fddp(
        problem("walk"), on_iteration=report, library=SolutionLibrary([neighbour()])
    )
    assert [stage.guess for stage in solution.stages] == [
        "solved neighbour",
        "coarse, 4 x the time step",
        "coarse, 2 x the time step",
        "coarse-to-fine",
    ]
    assert solution.stages[0].iterations == 1 and not solution.stages[0].converged
    assert solution.converged
    assert fddp_backend.start_of(solution) == "coarse, 4 x the time step"  # not the neighbour
    cold = solved("walk").stats.cost
    assert abs(solution.cost - cold) <= SAME_COST * cold
    assert iterations == sorted(iterations) and len(set(iterations)) == len(iterations)
    assert all(b >= a for a, b in itertools.pairwise(fractions)) and fractions[-1] <= 1.0


def test_a_neighbour_that_cannot_be_moved_is_skipped_and_logged(monkeypatch, caplog) -> None:
    monkeypatch.setattr(fddp_transfer, "TRANSFER_MAX_STEPS", 0)
    with caplog.at_level(logging.WARNING, logger="solver.ocp.fddp_backend"):
        solution = solve_fddp(problem("walk"), library=SolutionLibrary([neighbour()]))
    assert "warm start from a solved neighbour skipped" in caplog.text
    assert solution.stages[0].guess == "coarse, 4 x the time step" and solution.converged
