"""Another wearer's solved walk as the start of a walk (SolvedMotion.related, issue 15).

The default walk's solution stands in for a stored record where only the record's fields
matter (related() reads its shapes and wearer); the warm solve uses a real 1.75 m / 70 kg
walk, solved cold once for this module.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
from solved import solved

import solver.ocp.fddp_backend as fddp_backend
from solver.jobs import parse_wearer
from solver.model import build_model
from solver.ocp import build_problem, parse_params, solve
from solver.ocp.fddp_backend import solve_fddp
from solver.ocp.fddp_library import (
    RELATED_HEIGHT_M,
    SolutionLibrary,
    SolvedMotion,
    carried_weight_n,
)
from solver.ocp.fddp_store import SolutionStore
from solver.ocp.fddp_transfer import transfer
from solver.ocp.problem import Problem

STORED = (1.75, 70.0)  # the stored wearer: stature [m], body mass [kg]
SUPPORT = 0.38
SAME_COST = 1e-5  # relative: the optimum of the cold solve


@cache
def walk(height_m: float, mass_kg: float, support: float = SUPPORT) -> Problem:
    wearer = parse_wearer({"height_m": height_m, "body_mass_kg": mass_kg})
    params = parse_params("walk", {"body_weight_support": support})
    return build_problem(build_model(wearer), params)


def record_for(problem: Problem) -> SolvedMotion:
    """A record of ``problem`` holding the default walk's states and torques."""
    default = solved("walk")
    xs = np.hstack([default.q, default.v])
    return SolvedMotion.of(problem, xs, default.tau, default.stats.cost)


@cache
def stored_solve() -> SolvedMotion:
    """The 1.75 m / 70 kg walk solved cold."""
    solution = solve_fddp(walk(*STORED))
    assert solution.converged
    return SolvedMotion.of(walk(*STORED), solution.xs, solution.us, solution.cost)


def test_a_near_wearers_walk_is_related_a_far_ones_or_the_same_models_is_not() -> None:
    stored = record_for(walk(*STORED))
    assert stored.wearer_height_m == STORED[0]
    assert stored.carried_weight_n == carried_weight_n(walk(*STORED))
    assert stored.related(walk(1.70, 65.0)) and not stored.compatible(walk(1.70, 65.0))
    assert stored.related(walk(1.75, 80.0))  # 8.7 % more weight carried (of the larger)
    assert not stored.related(walk(*STORED)) and stored.compatible(walk(*STORED))  # the same
    assert not stored.related(walk(STORED[0] - RELATED_HEIGHT_M - 0.02, 65.0))  # too short
    assert not stored.related(walk(1.75, 105.0))  # 25 % more weight carried
    assert not stored.related(walk(1.75, 70.0, 0.1))  # 31 % more weight carried
    default = build_problem(build_model(), parse_params("walk", {}))
    assert not stored.related(default)  # no wearer
    nearest = SolutionLibrary([record_for(walk(1.80, 80.0)), stored]).nearest_related(
        walk(1.72, 68.0)
    )
    assert nearest is not None and nearest.wearer_height_m == STORED[0]


def test_the_new_fields_round_trip_and_a_record_without_them_is_related_to_none(
    tmp_path: Path,
) -> None:
    stored = record_for(walk(*STORED))
    path = tmp_path / "walk.npz"
    stored.save(path)
    loaded = SolvedMotion.load(path)
    assert (loaded.carried_weight_n, loaded.geometry, loaded.wearer_height_m) == (
        stored.carried_weight_n,
        stored.geometry,
        stored.wearer_height_m,
    )
    assert loaded.related(walk(1.70, 65.0))
    with np.load(path) as data:
        arrays = {name: data[name] for name in data.files}
    meta = json.loads(str(arrays["meta"]))
    for name in ("carried_weight_n", "geometry", "wearer_height_m"):
        del meta[name]  # as a record written before them
    np.savez(path, **{**arrays, "meta": np.array(json.dumps(meta))})
    older = SolvedMotion.load(path)
    assert older.carried_weight_n is None and not older.related(walk(1.70, 65.0))
    assert older.compatible(walk(*STORED))  # still a neighbour of its own wearer's walks


def test_the_torques_are_scaled_by_the_carried_weights() -> None:
    stored, target = record_for(walk(*STORED)), walk(1.70, 65.0)
    states, torques = transfer(target, stored)
    ratio = carried_weight_n(target) / carried_weight_n(walk(*STORED))
    assert 0.9 < ratio < 0.97
    np.testing.assert_allclose(np.array(torques), ratio * stored.us, rtol=1e-12)
    np.testing.assert_array_equal(states[0], target.x0)


def test_a_near_wearers_stored_walk_starts_the_walk_and_reaches_the_cold_optimum(
    tmp_path: Path,
) -> None:
    """From the store as a worker reads it: the 1.70 m / 65 kg walk starts from the stored
    1.75 m / 70 kg one (8-18 iterations for eight such wearers; cold: 5,842 knot-iterations
    for this one), reaches the cold solve's cost and passes its validation."""
    store = SolutionStore(tmp_path / "store")
    store.keep(walk(*STORED), stored_solve())
    target = walk(1.70, 65.0)
    library = store.library_for(target)
    assert len(library) == 1
    trajectory = solve(target, "fddp", fddp_library=library)
    stats = trajectory.stats
    assert stats.extra["start"] == fddp_backend.RELATED and stats.converged
    assert stats.iterations <= fddp_backend.RELATED_SHARE * 200
    cold = solve_fddp(target)
    assert stats.extra["knot_iterations"] < 0.7 * cold.knot_iterations
    assert abs(stats.cost - cold.cost) <= SAME_COST * cold.cost
    assert trajectory.validation["passed"]  # MuJoCo replay included


def test_a_related_solve_that_fails_falls_back_to_the_cold_chain(monkeypatch) -> None:
    monkeypatch.setattr(fddp_backend, "RELATED_SHARE", 1 / 200)  # one iteration
    target = walk(1.70, 65.0)
    solution = solve_fddp(target, library=SolutionLibrary([stored_solve()]))
    assert [stage.guess for stage in solution.stages][:2] == [
        fddp_backend.RELATED,
        "coarse, 4 x the time step",
    ]
    assert solution.stages[0].iterations == 1 and not solution.stages[0].converged
    assert solution.converged
    assert fddp_backend.start_of(solution) == "coarse, 4 x the time step"
