"""Reading the runner's results (the solver's ``MotionResult``) and errors; resolving it and
its warm-up."""

from __future__ import annotations

import hashlib
import logging
import subprocess
import sys
import threading

import numpy as np
import pytest
import warm_runner
from pydantic import ValidationError
from service_harness import Service

import solver.jobs as solver_jobs
from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.errors import RunnerNotFound
from server.queue.runner import (
    MalformedResult,
    describe_error,
    is_cancellation,
    read_result,
    resolve_hook,
    resolve_runner,
)
from server.queue.worker import Worker
from server.settings import Settings
from solver.jobs import InvalidParameters, JobCancelled, MotionResult

DATA = b"EXOTRAJ 1\n{}\n"


def _result(**overrides: object) -> MotionResult:
    fields = {
        "trajectory_file": DATA,
        "content_hash": hashlib.sha256(DATA).hexdigest(),
        "summary": {
            "converged": np.bool_(True),
            "iterations": np.int64(12),
            "cost": np.float64(3.5),
            "solve_time_s": 0.1,
            "backend": "fddp",
        },
        "validation": {
            "passed": True,
            "checks": {"v": {"value": np.float32(1.0), "limit": float("inf"), "passed": True}},
        },
        "series": {"t": np.linspace(0, 1, 3), "knee": (0.1, 0.2, 0.3)},
    }
    return MotionResult(**(fields | overrides))


def test_results_are_checked_and_made_json_safe() -> None:
    output = read_result(_result())
    assert output.summary == {
        "converged": True,
        "iterations": 12,
        "cost": 3.5,
        "solve_time_s": 0.1,
        "backend": "fddp",
    }
    assert output.validation["checks"]["v"] == {"value": 1.0, "limit": "inf", "passed": True}
    assert output.series == {"t": [0.0, 0.5, 1.0], "knee": [0.1, 0.2, 0.3]}
    assert isinstance(output, MotionResult) and output.validation_passed


def test_anything_but_the_solvers_result_type_is_refused() -> None:
    with pytest.raises(MalformedResult, match="returned dict, not a MotionResult"):
        read_result(vars(_result()))


@pytest.mark.parametrize(
    "overrides, message",
    [
        ({"content_hash": "0" * 64}, "content_hash is not the SHA-256"),
        ({"series": None}, "not storable"),
        ({"summary": {"x": object()}}, "cannot store a object"),
    ],
)
def test_malformed_results_are_refused_with_the_reason(overrides: dict, message: str) -> None:
    with pytest.raises(MalformedResult, match=message):
        read_result(_result(**overrides))


def test_errors_carry_the_solvers_details() -> None:
    error = InvalidParameters("duration_s", "must be positive")
    assert describe_error(error) == {
        "type": "InvalidParameters",
        "message": str(error),
        "field": "duration_s",
        "reason": "must be positive",
    }


def test_only_the_solvers_cancellation_type_is_a_cancellation() -> None:
    namesake = type("JobCancelled", (Exception,), {})  # the same name is not the same type
    assert is_cancellation(JobCancelled("stop"))
    assert not is_cancellation(namesake())
    assert not is_cancellation(RuntimeError())


@pytest.mark.parametrize(
    "path, message",
    [("no_such_module_xyz:run", "cannot import"), ("service_runner:missing", "not a callable")],
)
def test_unresolvable_runners_are_named(path: str, message: str) -> None:
    with pytest.raises(RunnerNotFound, match=message):
        resolve_runner(path)


def test_the_runner_setting_must_be_an_import_path() -> None:
    with pytest.raises(ValidationError, match="module:function"):
        Settings(job_runner="solver.jobs.run_motion")
    assert Settings().job_runner == "solver.jobs:run_motion"


def test_a_runner_module_may_have_a_warm_up() -> None:
    assert resolve_hook("warm_runner:run_motion", "warm_up") is warm_runner.warm_up
    assert resolve_hook("service_runner:run_motion", "warm_up") is None  # it has none
    assert resolve_hook("solver.jobs:run_motion", "warm_up") is solver_jobs.warm_up
    with pytest.raises(RunnerNotFound, match="cannot import"):
        resolve_hook("no_such_module_xyz:run", "warm_up")


def test_the_worker_warms_its_configured_runner_up_once_before_it_polls(tmp_path, caplog) -> None:
    settings = Settings(job_runner="warm_runner:run_motion", data_dir=tmp_path)
    db = Database(make_engine(settings))
    upgrade(db.engine)
    warm_runner.CALLS.clear()
    worker = Worker(db, settings)
    assert worker.run(max_jobs=0) == 0 and warm_runner.CALLS == ["warm_up"]
    # a runner handed over directly is not the configured one's: no warm-up
    assert Worker(db, settings, runner=warm_runner.run_motion).warm_up is None
    # a failing warm-up is logged, and the worker goes on to poll
    warm_runner.FAIL = True
    try:
        with caplog.at_level(logging.ERROR, logger="server.queue.worker"):
            assert Worker(db, settings).run(max_jobs=0) == 0
    finally:
        warm_runner.FAIL = False
    assert "warm-up of warm_runner:run_motion failed" in caplog.text
    assert warm_runner.CALLS == ["warm_up", "warm_up"]
    # a worker told to stop before it starts does not warm up
    stopped = Worker(db, settings)
    stopped.stop()
    stopped.run()
    assert warm_runner.CALLS == ["warm_up", "warm_up"]
    db.dispose()


def test_the_solver_warm_up_builds_the_default_models_hybrid_model() -> None:
    """In a fresh interpreter (this one may have built it already): after the warm-up the
    solver's libraries are imported and the default model's hybrid model is built."""
    script = """
import sys
from solver.jobs import warm_up
from solver.hybrid import build
from solver.model import build_model
before = build_model(None).identity in build._SHARED
warm_up()
after = build_model(None).identity in build._SHARED
libraries = all(name in sys.modules for name in ("crocoddyl", "casadi", "mujoco", "matplotlib"))
print(before, after, libraries)
"""
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True, timeout=300
    )
    assert done.stdout.split() == ["False", "True", "True"], done.stdout + done.stderr


def test_the_worker_runs_its_runners_after_job_hook_once_each_outcome_is_stored(
    service: Service, caplog
) -> None:
    """After a success and after a failure, with the outcome already readable through the
    API; a failing hook is logged and the job stays succeeded; a runner handed over
    directly has no hook."""
    settings = service.settings.model_copy(update={"job_runner": "warm_runner:run_motion"})
    db = service.database()
    jobs: list[int] = []
    warm_runner.AFTER.clear()
    try:
        with service.login("ther_a") as client:
            body = {"code": "HOOK-1", "height_m": 1.7, "body_mass_kg": 70.0}
            patient = client.post("/patients", json=body).raise_for_status().json()["id"]

            def plan(**params: object) -> int:
                motion = {"patient_id": patient, "type": "sit", "params": {"steps": 1, **params}}
                return client.post("/motions", json=motion).raise_for_status().json()["job_id"]

            warm_runner.SEEN = lambda: client.get(f"/jobs/{jobs[-1]}").json()["state"]
            worker = Worker(db, settings)
            assert worker.after_job is warm_runner.after_job
            jobs.append(plan())
            assert worker.run_one()
            jobs.append(plan(bad_field="steps"))  # the runner raises: the job fails
            assert worker.run_one()
            warm_runner.FAIL_AFTER = True
            jobs.append(plan())
            with caplog.at_level(logging.ERROR, logger="server.queue.worker"):
                assert worker.run_one()
            assert [seen for _, seen in warm_runner.AFTER] == ["succeeded", "failed", "succeeded"]
            # in the thread that ran the job: the casadi functions it built are written there
            assert {thread for thread, _ in warm_runner.AFTER} == {threading.get_ident()}
            assert f"job {jobs[-1]}: the runner's after-job hook failed" in caplog.text
            assert client.get(f"/jobs/{jobs[-1]}").json()["state"] == "succeeded"
        assert Worker(db, settings, runner=warm_runner.run_motion).after_job is None
    finally:
        warm_runner.SEEN, warm_runner.FAIL_AFTER = None, False
        warm_runner.AFTER.clear()
        db.dispose()
