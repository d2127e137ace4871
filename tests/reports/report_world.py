"""The reports' world: one sit planned by the real solver for a 1.60 m / 50 kg patient, run
to completion on the simulated robot, run again and stopped by the therapist mid-motion,
and a third session scheduled but never run; all over real HTTP."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from sqlalchemy import select

sys.path.insert(0, str(Path(__file__).parent.parent / "server"))  # the service harness
from service_harness import Heartbeat, Service, prepare_service

from server.models import SessionLog, SessionState, TherapySession
from server.session_logs import append_batch, read_batches
from server.settings import DEFAULT_JOB_RUNNER

PATIENT = {"code": "REP-7", "height_m": 1.60, "body_mass_kg": 50.0}
# The console heartbeat goes over HTTP; a loaded 2-core machine can take most of a second
# per request (as in tests/supervisor/test_supervisor_flow.py).
SUPERVISOR = {"console_timeout_s": 3.0}
# The supervisor configures 20 simulated drives by SDO before it answers: about 10 s on an
# idle machine, more than a minute at a load average of 13.
SUPERVISOR_START_S = 240.0


@dataclass(frozen=True)
class World:
    """The running service and the ids of what it holds."""

    service: Service
    patient: int
    trajectory: dict[str, Any]
    completed: int
    stopped: int
    never_ran: int
    empty_patient: int


def wait_for(check: Any, timeout_s: float, what: str) -> Any:
    """Poll ``check()`` until it returns something true; AssertionError after the timeout."""
    deadline = time.monotonic() + timeout_s
    while not (value := check()):
        assert time.monotonic() < deadline, f"{what} not within {timeout_s} s"
        time.sleep(0.1)
    return value


def _planned_sit(client: httpx.Client, patient_id: int) -> dict[str, Any]:
    request = client.post(
        "/motions", json={"patient_id": patient_id, "type": "sit", "params": {}}
    ).json()

    def finished() -> dict[str, Any] | None:
        job = client.get(f"/jobs/{request['job_id']}").json()
        return job if job["state"] in ("succeeded", "failed") else None

    job = wait_for(finished, 900, "the sit solve")
    assert job["state"] == "succeeded", job
    trajectory = client.get(f"/trajectories/{job['trajectory_id']}").json()
    client.post(
        f"/trajectories/{trajectory['id']}/approval",
        json={"content_hash": trajectory["content_hash"]},
    ).raise_for_status()
    return trajectory


def _ended(client: httpx.Client, session_id: int) -> dict[str, Any]:
    def done() -> dict[str, Any] | None:
        session = client.get(f"/sessions/{session_id}").json()
        return session if session["state"] in ("completed", "aborted") else None

    return wait_for(done, 30, f"session {session_id} ending")


def _state(client: httpx.Client, states: set[str]) -> bool:
    return client.get("/supervisor").json()["state"] in states


def run_session(client: httpx.Client, trajectory: dict, stop_after_s: float | None) -> int:
    """Schedule, arm and start a session; stop it after ``stop_after_s`` [s] (None: let it
    complete); release the robot so that its CAN log is closed. Its id."""
    session_id = client.post("/sessions", json={"trajectory_id": trajectory["id"]}).json()["id"]
    # arming builds the set-point table: tens of seconds on a loaded machine (the API
    # itself waits up to ARM_TIMEOUT_S = 120 s)
    armed = client.post(f"/sessions/{session_id}/arm", timeout=150)
    assert armed.status_code == 200, armed.text
    with Heartbeat(client, session_id):
        client.post(f"/sessions/{session_id}/start").raise_for_status()
        if stop_after_s is not None:
            time.sleep(stop_after_s)
            client.post(f"/sessions/{session_id}/stop").raise_for_status()
        wait_for(lambda: _state(client, {"holding", "fault"}), 60, "holding")
    _ended(client, session_id)
    client.post("/supervisor/release").raise_for_status()
    return session_id


def prepared(data_dir: Path) -> Service:
    """A migrated service whose worker runs the real solver."""
    return prepare_service(data_dir, job_runner=DEFAULT_JOB_RUNNER, lease_s="30")


def build_world(service: Service) -> World:
    """Start the service (API, a real-solver worker, the supervisor) and run the sessions;
    the worker and the supervisor are stopped afterwards (the API keeps serving)."""
    service.start_server()
    service.start_worker("report-worker")
    service.start_supervisor(SUPERVISOR_START_S, **SUPERVISOR)
    with service.login("ther_a") as client:
        patient = client.post("/patients", json=PATIENT).json()["id"]
        empty = client.post("/patients", json={**PATIENT, "code": "REP-EMPTY"}).json()["id"]
        trajectory = _planned_sit(client, patient)
        completed = run_session(client, trajectory, None)
        service.stop_supervisor()  # a fresh robot, standing again (the sit ends seated)
        service.start_supervisor(SUPERVISOR_START_S, **SUPERVISOR)
        stopped = run_session(client, trajectory, 0.8)
        never_ran = client.post("/sessions", json={"trajectory_id": trajectory["id"]}).json()["id"]
    service.stop_worker("report-worker")
    service.stop_supervisor()
    return World(service, patient, trajectory, completed, stopped, never_ran, empty)


@pytest.fixture(scope="module")
def world(tmp_path_factory: pytest.TempPathFactory) -> Iterator[World]:
    """The world, built once per module (a sit solve and two runs: a minute or more)."""
    service = prepared(tmp_path_factory.mktemp("reports"))
    try:
        yield build_world(service)
    finally:
        service.stop()


def recorded_session(
    service: Service, like: int, batches: Iterator[tuple[float, float, np.ndarray, np.ndarray]]
) -> int:
    """A completed session of ``like``'s patient and trajectory whose logs are ``batches``
    of ``(t_start_s, period_s, reference, measured)`` on ``like``'s channels; its id."""
    db = service.database()
    try:
        with db.transaction("write") as session:
            model = session.get(TherapySession, like)
            channels = session.scalar(
                select(SessionLog.channels).where(SessionLog.session_id == like).limit(1)
            )
            therapy = TherapySession(
                patient_id=model.patient_id,
                trajectory_id=model.trajectory_id,
                approval_id=model.approval_id,
                state=SessionState.COMPLETED,
                started_at=model.started_at,
                ended_at=model.ended_at,
                end_reason="completed",
                created_by_id=model.created_by_id,
            )
            session.add(therapy)
            session.flush()
            session_id = therapy.id
        for t_start_s, period_s, reference, measured in batches:
            with db.transaction("write") as session:
                append_batch(
                    session,
                    session_id,
                    t_start_s=t_start_s,
                    period_s=period_s,
                    channels=channels,
                    reference=reference,
                    measured=measured,
                )
        return session_id
    finally:
        db.dispose()


def logged_batches(service: Service, session_id: int) -> list[tuple[float, float, Any, Any]]:
    """The batches of a session as stored: ``(t_start_s, period_s, reference, measured)``."""
    db = service.database()
    try:
        with db.session("read") as session:
            return [
                (row.t_start_s, row.period_s, reference, measured)
                for row, reference, measured in read_batches(
                    session, session_id, after_seq=-1, limit=100_000
                )
            ]
    finally:
        db.dispose()


LONGEST_S = 30.0  # MAX_KNOTS (600) x MAX_TIME_STEP_S (0.05 s): the longest motion planned
FASTEST_HZ = 1000  # the paper's rate, the fastest the CAN layout carries


def longest_batches(
    width: int, duration_s: float = LONGEST_S, rate_hz: int = FASTEST_HZ, rows: int = 100
) -> Iterator[tuple[float, float, np.ndarray, np.ndarray]]:
    """Batches of ``rows`` samples of ``width`` channels at ``rate_hz`` for ``duration_s``:
    smooth references and measurements 1e-3 off them."""
    period = 1.0 / rate_hz
    phase = np.linspace(0.0, 1.0, width)
    for k in range(round(duration_s * rate_hz / rows)):
        t = (k * rows + np.arange(rows))[:, None] * period
        reference = 0.05 * np.sin(2 * np.pi * 0.3 * t + phase)
        yield k * rows * period, period, reference, reference + 1e-3 * np.cos(5 * t + phase)
