"""The server contract of solver.jobs.run_motion."""

from __future__ import annotations

import hashlib

import casadi as ca
import pytest

from solver.errors import Infeasible, InvalidParameters
from solver.jobs import JobCancelled, MotionResult, after_job, run_motion
from solver.ocp.casadi_cache import pending_writes, write_pending
from solver.trajectory import from_bytes


def _run(
    kind: str,
    params: dict,
    wearer: dict | None = None,
    cancel_after: int | None = None,
) -> tuple[MotionResult, list[dict]]:
    progress: list[dict] = []
    result = run_motion(
        kind,
        params,
        wearer=wearer,
        on_progress=progress.append,
        should_cancel=lambda: cancel_after is not None and len(progress) >= cancel_after,
    )
    return result, progress


@pytest.mark.slow
def test_sit_job_returns_file_hash_summary_validation_and_series() -> None:
    result, progress = _run("sit", {"backend": "fddp"})
    assert result.content_hash == hashlib.sha256(result.trajectory_file).hexdigest()
    trajectory = from_bytes(result.trajectory_file)
    assert trajectory.kind == "sit" and trajectory.validation == result.validation
    assert set(result.summary) >= {"converged", "iterations", "solve_time_s", "cost", "backend"}
    assert result.summary["backend"] == "fddp" and result.validation["passed"]
    assert {"t", "right_knee", "left_hip_pitch", "right_ankle_pitch"} <= set(result.series)
    # Crocoddyl reports the converging iteration too, so one report more than iterations.
    assert result.summary["iterations"] <= len(progress) <= result.summary["iterations"] + 1
    assert [p["iteration"] for p in progress] == list(range(1, len(progress) + 1))
    assert set(progress[0]) == {"iteration", "cost", "feasibility", "fraction"}


@pytest.mark.slow
def test_a_casadi_job_leaves_its_cache_files_to_the_after_job_hook(tmp_path) -> None:
    """The stage functions a casadi job builds are not written in the job's time; the
    worker's after-job hook writes them, whole."""
    write_pending()  # what earlier tests left

    def job() -> MotionResult:
        return run_motion(
            "sit",
            {"backend": "casadi"},
            wearer=None,
            on_progress=lambda progress: None,
            should_cancel=lambda: False,
            casadi_cache_dir=tmp_path,
            fddp_library_dir=None,
        )

    result = job()
    assert result.validation["passed"] and not list(tmp_path.iterdir())
    assert pending_writes() == 4  # the stage function, its Jacobian, gradient and Hessian
    after_job()
    saved = sorted(tmp_path.glob("*.casadi"))
    assert len(saved) == 4 and pending_writes() == 0
    # what a later job loads (a second job would compile them with gcc in the background)
    assert sorted(ca.Function.load(str(path)).n_in() for path in saved) == [4, 4, 4, 6]


@pytest.mark.slow
def test_job_with_a_wearer_uses_the_loaded_model() -> None:
    result, _ = _run("stand", {}, wearer={"height_m": 1.75, "body_mass_kg": 70.0})
    assert (
        from_bytes(result.trajectory_file).model_identity
        != from_bytes(_run("stand", {})[0].trajectory_file).model_identity
    )


@pytest.mark.slow
def test_cancel_raises_job_cancelled() -> None:
    with pytest.raises(JobCancelled):
        _run("stand", {}, cancel_after=1)


@pytest.mark.parametrize(
    ("params", "wearer", "field"),
    [
        ({"backend": "snopt"}, None, "backend"),
        ({"com_drop_m": -1.0}, None, "com_drop_m"),
        ({"steps": 4}, None, "steps"),
        ({}, {"height_m": 3.0, "body_mass_kg": 70.0}, "wearer.height_m"),
        ({}, {"height_m": 1.8}, "wearer.body_mass_kg"),
    ],
)
def test_bad_parameters_name_the_field(params: dict, wearer: dict | None, field: str) -> None:
    with pytest.raises(InvalidParameters) as caught:
        _run("sit", params, wearer)
    assert caught.value.field == field


def test_infeasible_drop_names_the_knee_limit() -> None:
    with pytest.raises(Infeasible, match="knee range"):
        _run("sit", {"com_drop_m": 0.3})
