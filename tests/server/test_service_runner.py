"""Reading the runner's results (the solver's ``MotionResult``) and errors; resolving it."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest
from pydantic import ValidationError

from server.errors import RunnerNotFound
from server.queue.runner import (
    MalformedResult,
    describe_error,
    is_cancellation,
    read_result,
    resolve_runner,
)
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
