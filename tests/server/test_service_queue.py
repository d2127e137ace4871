"""The job queue with real worker processes, on SQLite and on the real PostgreSQL.

Workers run ``service_runner`` (sleeps in steps, reports progress, honours cancellation,
logs each start and finish with its pid), so executions are counted across processes,
including processes killed with SIGKILL.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Iterator

import httpx
import pytest
from service_harness import Service
from service_queue import count, job_state, ledger_events, submit, wait_until
from sqlalchemy import func, select

from server.models import Job, Trajectory

pytestmark = pytest.mark.slow


@pytest.fixture
def therapist(
    queue_service: Service, request: pytest.FixtureRequest
) -> Iterator[tuple[httpx.Client, int]]:
    """``ther_a``'s client and a new patient of theirs."""
    code = f"Q-{abs(hash(request.node.name)) % 10**8}"
    with queue_service.login("ther_a") as client:
        patient = client.post(
            "/patients", json={"code": code, "height_m": 1.8, "body_mass_kg": 80.0}
        ).json()
        yield client, patient["id"]


def _trajectories_of(service: Service, job_id: int) -> int:
    db = service.database()
    with db.session() as session:
        n = session.scalar(select(func.count()).where(Trajectory.job_id == job_id))
    db.dispose()
    return n


def test_kill_9_mid_solve_completes_once_on_another_worker(
    queue_service: Service, therapist: tuple[httpx.Client, int]
) -> None:
    client, patient = therapist
    first = queue_service.start_worker("w-doomed")
    job_id = submit(client, patient, {"tag": "k9", "steps": 30, "step_s": 0.05})
    wait_until(
        lambda: (client.get(f"/jobs/{job_id}").json()["progress"] or {}).get("iteration", 0) >= 3,
        15,
        "the first worker's progress",
    )
    queue_service.stop_worker("w-doomed", signal.SIGKILL)
    queue_service.start_worker("w-heir")
    wait_until(lambda: job_state(client, job_id) == "succeeded", 30, "the job to succeed")

    job = client.get(f"/jobs/{job_id}").json()
    starts = [pid for event, tag, pid in ledger_events(queue_service.ledger) if event == "start"]
    finishes = [pid for event, tag, pid in ledger_events(queue_service.ledger) if event == "finish"]
    assert job["attempts"] == 2
    assert len(starts) == 2 and starts[0] == first.pid and starts[1] != first.pid
    assert finishes == [starts[1]]
    assert _trajectories_of(queue_service, job_id) == 1


@pytest.mark.parametrize("n_workers, n_jobs", [(3, 12)])
def test_n_workers_m_jobs_each_solved_exactly_once(
    queue_service: Service,
    therapist: tuple[httpx.Client, int],
    n_workers: int,
    n_jobs: int,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # These workers hold 60 s leases, not the module's 2 s: three of them start at once,
    # importing the solver on a shared 2-core host, and a fresh clone's CI once saw one
    # stall past 2 s after its claim, so its lease lapsed and the job ran again (as it
    # should; the lapse is what the kill -9 and dying-worker tests are about, not this one).
    # 10 s was not enough either: on 2026-12-17 all three workers stood still for 22 s
    # while the other test process started a fresh `exo up` (compiling its hybrid model,
    # a browser), and job 2's lease lapsed on w2 ("lease lost; result discarded").
    monkeypatch.setitem(queue_service.env, "EXO_LEASE_S", "60")
    client, patient = therapist
    jobs = [
        submit(client, patient, {"tag": f"m{i}", "steps": 3, "step_s": 0.03}) for i in range(n_jobs)
    ]
    for i in range(n_workers):
        queue_service.start_worker(f"w{i}")
    wait_until(lambda: all(job_state(client, j) == "succeeded" for j in jobs), 180, "every job")
    tags = {f"m{i}" for i in range(n_jobs)}
    assert count(queue_service.ledger, "start") == dict.fromkeys(tags, 1)
    assert count(queue_service.ledger, "finish") == dict.fromkeys(tags, 1)
    assert all(client.get(f"/jobs/{j}").json()["attempts"] == 1 for j in jobs)
    assert all(_trajectories_of(queue_service, j) == 1 for j in jobs)
    pids = {pid for _, _, pid in ledger_events(queue_service.ledger)}
    assert len(pids) >= 2, "the queue was not shared between worker processes"


def test_cancel_stops_a_running_job_and_a_queued_one(
    queue_service: Service, therapist: tuple[httpx.Client, int]
) -> None:
    client, patient = therapist
    queued = submit(client, patient, {"tag": "never", "steps": 1})
    cancelled = client.post(f"/jobs/{queued}/cancel").json()
    assert cancelled["state"] == "cancelled"

    queue_service.start_worker("w-cancel")
    running = submit(client, patient, {"tag": "long", "steps": 200, "step_s": 0.05})
    wait_until(lambda: job_state(client, running) == "running", 15, "the job to run")
    answer = client.post(f"/jobs/{running}/cancel").json()
    assert answer["cancel_requested"] is True
    asked = time.monotonic()
    wait_until(lambda: job_state(client, running) == "cancelled", 10, "the job to stop")
    assert time.monotonic() - asked < 5.0  # 200 x 0.05 s = 10 s had it run on
    assert count(queue_service.ledger, "cancelled")["long"] == 1
    assert count(queue_service.ledger, "finish")["long"] == 0
    assert "never" not in count(queue_service.ledger, "start")
    assert client.post(f"/jobs/{running}/cancel").status_code == 409


def test_sigterm_hands_the_running_job_back(
    queue_service: Service, therapist: tuple[httpx.Client, int]
) -> None:
    client, patient = therapist
    queue_service.start_worker("w-term")
    job_id = submit(client, patient, {"tag": "handback", "steps": 100, "step_s": 0.05})
    wait_until(lambda: job_state(client, job_id) == "running", 15, "the job to run")
    assert queue_service.stop_worker("w-term", signal.SIGTERM) == 0
    job = client.get(f"/jobs/{job_id}").json()
    assert (job["state"], job["attempts"]) == ("queued", 0)


def test_invalid_parameters_fail_the_job_with_field_and_reason(
    queue_service: Service, therapist: tuple[httpx.Client, int]
) -> None:
    client, patient = therapist
    queue_service.start_worker("w-bad")
    job_id = submit(client, patient, {"tag": "bad", "bad_field": "duration_s"})
    wait_until(lambda: job_state(client, job_id) == "failed", 15, "the job to fail")
    error = client.get(f"/jobs/{job_id}").json()["error"]
    assert error["type"] == "InvalidParameters"
    assert (error["field"], error["reason"]) == ("duration_s", "rejected by the test runner")


def test_a_job_whose_workers_keep_dying_fails_with_its_reason(
    queue_service: Service, therapist: tuple[httpx.Client, int]
) -> None:
    """max_attempts = 3: three claims die with SIGKILL, the fourth claim fails the job."""
    client, patient = therapist
    job_id = submit(client, patient, {"tag": "cursed", "steps": 400, "step_s": 0.05})
    for attempt in range(1, 4):
        queue_service.start_worker(f"w-die{attempt}")
        wait_until(
            lambda a=attempt: count(queue_service.ledger, "start")["cursed"] == a,
            15,
            f"attempt {attempt}",
        )
        queue_service.stop_worker(f"w-die{attempt}", signal.SIGKILL)
    queue_service.start_worker("w-last")
    wait_until(lambda: job_state(client, job_id) == "failed", 15, "the job to fail")
    job = client.get(f"/jobs/{job_id}").json()
    assert job["error"]["type"] == "lease_expired"
    assert "3 attempts" in job["error"]["message"]
    assert count(queue_service.ledger, "start")["cursed"] == 3
    db = queue_service.database()
    with db.session() as session:
        assert session.get(Job, job_id).lease_owner is None
    db.dispose()


def test_a_slow_iteration_keeps_its_lease(
    queue_service: Service, therapist: tuple[httpx.Client, int]
) -> None:
    """One 5 s iteration without progress reports, lease 2 s, a second worker waiting:
    the heartbeat thread keeps the lease, so the job runs once."""
    client, patient = therapist
    queue_service.start_worker("w-slow")
    job_id = submit(client, patient, {"tag": "slow", "steps": 1, "step_s": 5.0})
    wait_until(lambda: job_state(client, job_id) == "running", 15, "the job to run")
    queue_service.start_worker("w-waiting")
    wait_until(lambda: job_state(client, job_id) == "succeeded", 20, "the job to succeed")
    assert client.get(f"/jobs/{job_id}").json()["attempts"] == 1
    assert count(queue_service.ledger, "start")["slow"] == 1
