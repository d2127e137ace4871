"""The whole flow over real HTTP against uvicorn, a real SQLite file and a real worker."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from service_flow import run_flow
from service_harness import Service, prepare_service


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
    """Same flow, the worker running the default runner ``solver.jobs:run_motion``."""
    pytest.importorskip("solver.jobs", reason="solver.jobs not available yet")
    svc = prepare_service(tmp_path, job_runner="solver.jobs:run_motion", lease_s="30")
    svc.start_server()
    svc.start_worker("solver-worker")
    try:
        with svc.login("ther_a") as client:
            flow = run_flow(
                client,
                "FLOW-SOLVER",
                {"type": "stand", "params": {"backend": "fddp"}},
                timeout_s=600,
            )
        assert flow["trajectory"]["summary"]["backend"] == "fddp"
        assert flow["trajectory"]["validation"]["passed"] is True
    finally:
        svc.stop()
