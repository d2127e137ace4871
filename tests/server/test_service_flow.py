"""The whole flow over real HTTP against uvicorn, a real SQLite file and a real worker."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from service_flow import approve_and_schedule, run_flow, solve_flow
from service_harness import Service, prepare_service

from server.settings import DEFAULT_JOB_RUNNER


@pytest.fixture
def service_with_worker(service: Service) -> Iterator[Service]:
    """The module's server plus one worker running the test runner."""
    service.start_worker("flow-worker")
    yield service
    service.stop_worker("flow-worker")


def test_flow_patient_to_session_with_progress_stream(service_with_worker: Service) -> None:
    with service_with_worker.login("ther_a") as client:
        flow = run_flow(
            client,
            "FLOW-1",
            {"type": "stand", "params": {"steps": 8, "step_s": 0.05}},
            timeout_s=30,
        )
    progress = [data["progress"] for name, data in flow["events"] if name == "progress"]
    iterations = [p["iteration"] for p in progress]
    assert len(progress) >= 2, flow["events"]
    assert iterations == sorted(iterations) and iterations[-1] <= 8
    assert flow["job"]["progress"]["fraction"] == 1.0
    assert flow["job"]["attempts"] == 1


@pytest.mark.slow
def test_flow_with_the_real_solver(tmp_path: Path) -> None:
    """Same flow, the worker running the default runner ``solver.jobs:run_motion``.

    The service's part is asserted in full, and approval needs the solver's own validation
    of the default stand motion to pass.
    """
    svc = prepare_service(tmp_path, job_runner=DEFAULT_JOB_RUNNER, lease_s="30")
    svc.start_server()
    svc.start_worker("solver-worker")
    try:
        with svc.login("ther_a") as client:
            solved = solve_flow(
                client,
                "FLOW-SOLVER",
                {"type": "stand", "params": {"backend": "fddp"}},
                timeout_s=600,
            )
            trajectory = solved["trajectory"]
            assert trajectory["summary"]["backend"] == "fddp"
            assert any(name == "progress" for name, _ in solved["events"])
            failed = sorted(
                name
                for name, check in trajectory["validation"]["checks"].items()
                if not check["passed"]
            )
            assert trajectory["validation_passed"], f"failed checks: {failed}"
            approve_and_schedule(client, trajectory)
    finally:
        svc.stop()
