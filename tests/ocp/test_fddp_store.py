"""The worker's solution store (solver.ocp.fddp_store) and run_motion's use of it."""

from __future__ import annotations

import logging
import os
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from solved import exo, problem, solved

from solver.cache import STALE_TEMPORARY_S
from solver.jobs import run_motion
from solver.ocp import build_problem
from solver.ocp.fddp_library import SolvedMotion
from solver.ocp.fddp_store import SolutionStore


def _sit(cop_margin_m: float | None = None):
    """The default sit, or the same schedule and start with another CoP margin."""
    base = problem("sit")
    if cop_margin_m is None:
        return base
    return build_problem(exo(), replace(base.params, cop_margin_m=cop_margin_m))


def _record() -> SolvedMotion:
    """The default sit's solution: it stands in for any of the sits here (the store looks
    at the problem a record is kept for, not at its numbers)."""
    return SolvedMotion.of_trajectory(problem("sit"), solved("sit"))


def test_a_kept_solution_is_found_again_and_replaced_by_a_newer_one(tmp_path: Path) -> None:
    store = SolutionStore(tmp_path / "store")
    sit = _sit()
    assert len(store.library_for(sit)) == 0  # the directory does not exist yet
    path = store.keep(sit, _record())
    assert path is not None and path.name.startswith("sit-") and path.suffix == ".npz"
    assert store.keep(sit, _record()) == path  # the same problem: the same file
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]
    assert path.stat().st_mode & 0o777 == 0o644  # readable by a worker of another user
    (found,) = store.library_for(sit).solutions
    assert found.cost == solved("sit").stats.cost and found.compatible(sit)


def test_another_problem_of_the_same_schedule_gets_its_own_file(tmp_path: Path) -> None:
    store = SolutionStore(tmp_path)
    first, second = _sit(), _sit(cop_margin_m=0.035)
    assert store.path_of(first) != store.path_of(second)
    store.keep(first, _record())
    store.keep(second, _record())
    assert len(store.library_for(first)) == 2  # both can seed either (same schedule, start)
    assert len(store.library_for(problem("stand"))) == 0  # another kind is not even read


def test_the_least_recently_written_files_are_pruned(tmp_path: Path) -> None:
    store = SolutionStore(tmp_path, max_per_kind=2)
    sits = [_sit(), _sit(cop_margin_m=0.035), _sit(cop_margin_m=0.04)]
    paths = []
    for age_s, sit in zip((30, 20), sits[:2], strict=True):
        paths.append(store.keep(sit, _record()))
        stamp = time.time() - age_s
        os.utime(paths[-1], (stamp, stamp))
    paths.append(store.keep(sits[2], _record()))
    assert sorted(tmp_path.glob("sit-*.npz")) == sorted(paths[1:])  # the oldest went


def test_unreadable_files_are_skipped_with_a_warning(tmp_path: Path, caplog) -> None:
    store = SolutionStore(tmp_path)
    sit = _sit()
    store.keep(sit, _record())
    (tmp_path / "sit-truncated.npz").write_bytes(store.path_of(sit).read_bytes()[:100])
    (tmp_path / "sit-text.npz").write_text("not a solution")
    with caplog.at_level(logging.WARNING, logger="solver.ocp.fddp_store"):
        assert len(store.library_for(sit)) == 1
    skipped = [r.getMessage() for r in caplog.records]
    assert len(skipped) == 2 and all("skipped invalid solution file" in m for m in skipped)


def test_files_of_the_wrong_layout_type_or_size_are_skipped(tmp_path: Path, caplog) -> None:
    """Garbage a cache may hold (another program's file, a hand edit, an old layout)
    never reaches the solver: read errors and wrong types are refused when loading, wrong
    sizes make a record incompatible."""
    store = SolutionStore(tmp_path)
    sit = _sit()
    good = store.keep(sit, _record())
    np.save(tmp_path / "sit-plain.npy", np.zeros(3))
    (tmp_path / "sit-plain.npy").rename(tmp_path / "sit-plain.npz")  # an .npy inside
    record = _record()
    with open(tmp_path / "sit-text-x0.npz", "wb") as file:
        replace(record, x0=np.array(["a"] * record.x0.size)).save_to(file)
    with open(tmp_path / "sit-nan.npz", "wb") as file:
        replace(record, xs=np.full_like(record.xs, np.nan)).save_to(file)
    with open(tmp_path / "sit-short.npz", "wb") as file:
        replace(record, xs=record.xs[:-3]).save_to(file)
    with caplog.at_level(logging.WARNING, logger="solver.ocp.fddp_store"):
        (found,) = store.library_for(sit).solutions
    assert found.xs.shape == record.xs.shape and good is not None
    assert len(caplog.records) == 3  # the short one loads but is not compatible
    assert "float64 expected" in caplog.text and "not finite" in caplog.text


def test_a_directory_that_cannot_be_written_is_logged_not_raised(tmp_path: Path, caplog) -> None:
    blocker = tmp_path / "a file"
    blocker.write_text("")
    store = SolutionStore(blocker / "store")  # a directory below a file cannot be made
    sit = _sit()
    with caplog.at_level(logging.WARNING, logger="solver.ocp.fddp_store"):
        assert store.keep(sit, _record()) is None
    assert "could not keep" in caplog.text
    assert len(store.library_for(sit)) == 0


def test_a_dead_writers_temporary_file_is_removed_a_fresh_one_kept(tmp_path: Path) -> None:
    store = SolutionStore(tmp_path)
    stale, fresh = tmp_path / ".sit-old-1.tmp", tmp_path / ".sit-new-2.tmp"
    for path in (stale, fresh):
        path.write_bytes(b"half a file")
    old = time.time() - STALE_TEMPORARY_S - 60
    os.utime(stale, (old, old))
    sit = _sit()
    store.keep(sit, _record())
    assert not stale.exists() and fresh.exists()


def test_a_bad_bound_is_refused() -> None:
    with pytest.raises(ValueError, match="at least 1"):
        SolutionStore(Path("unused"), max_per_kind=0)


@pytest.mark.slow
def test_run_motion_starts_a_walk_from_a_stored_neighbour_and_keeps_its_own(
    tmp_path: Path,
) -> None:
    walk = problem("walk")
    store = SolutionStore(tmp_path)
    store.keep(walk, SolvedMotion.of_trajectory(walk, solved("walk")))
    progress: list[dict] = []
    result = run_motion(
        "walk",
        {"step_length_m": 0.11},
        wearer=None,
        on_progress=progress.append,
        should_cancel=lambda: False,
        fddp_library_dir=tmp_path,
    )
    summary = result.summary
    assert summary["start"] == "solved neighbour" and summary["converged"]
    assert summary["validation_passed"] and summary["iterations"] < 30  # cold: 110
    assert [p["fraction"] for p in progress] == sorted(p["fraction"] for p in progress)
    assert len(list(tmp_path.glob("walk-*.npz"))) == 2  # the new walk kept beside the old


def test_the_casadi_backends_fddp_warm_start_starts_from_the_library() -> None:
    from solver.ocp.casadi_warm_start import fddp_warm_start
    from solver.ocp.fddp_library import SolutionLibrary

    sit = _sit(cop_margin_m=0.035)
    library = SolutionLibrary([_record()])
    warm = fddp_warm_start(sit, None, None, library)
    assert warm.stats.extra["start"] == "solved neighbour" and warm.stats.converged
    assert fddp_warm_start(sit, None, None).stats.extra["start"] == "reference"
