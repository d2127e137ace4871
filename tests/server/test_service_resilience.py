"""Workers against a database that is briefly unavailable (locked by another writer)."""

from __future__ import annotations

import sqlite3
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from service_harness import Service, prepare_service
from service_queue import job_state, ledger_events, submit, wait_until

pytestmark = pytest.mark.slow


@pytest.fixture
def locked_db_service(tmp_path: Path) -> Iterator[Service]:
    """A server on SQLite whose processes give up on a lock after 200 ms (not 10 s)."""
    svc = prepare_service(tmp_path, sqlite_busy_timeout_ms="200", lease_s="2")
    svc.start_server()
    yield svc
    svc.stop()


def _hold_write_lock(svc: Service, seconds: float) -> None:
    """Hold SQLite's write lock for ``seconds`` [s], as a backup or another tool may."""
    con = sqlite3.connect(svc.data_dir / "exo.sqlite", isolation_level=None, timeout=5)
    try:
        con.execute("BEGIN IMMEDIATE")
        time.sleep(seconds)
        con.execute("COMMIT")
    finally:
        con.close()


def _polling(svc: Service, worker_id: str) -> bool:
    return "polling" in (svc.data_dir / f"{worker_id}.log").read_text()


def test_an_idle_worker_survives_a_locked_database(locked_db_service: Service) -> None:
    svc = locked_db_service
    worker = svc.start_worker("w-idle")
    wait_until(lambda: _polling(svc, "w-idle"), 20, "the worker to start")
    _hold_write_lock(svc, 1.0)
    time.sleep(0.3)
    assert worker.poll() is None, (svc.data_dir / "w-idle.log").read_text()
    assert "database error, retrying" in (svc.data_dir / "w-idle.log").read_text()
    client = svc.login("ther_a")
    patient = client.post("/patients", json={"code": "R-1", "height_m": 1.7, "body_mass_kg": 70})
    job_id = submit(client, patient.json()["id"], {"tag": "after-lock"})
    wait_until(lambda: job_state(client, job_id) == "succeeded", 20, "the job after the lock")


def test_a_heartbeat_that_cannot_renew_for_a_lease_stops_the_runner(
    locked_db_service: Service,
) -> None:
    svc = locked_db_service
    client = svc.login("ther_a")
    patient = client.post("/patients", json={"code": "R-2", "height_m": 1.7, "body_mass_kg": 70})
    job_id = submit(client, patient.json()["id"], {"tag": "hb", "steps": 80, "step_s": 0.1})
    svc.start_worker("w-hb")
    wait_until(lambda: job_state(client, job_id) == "running", 20, "the claim")
    time.sleep(0.5)
    _hold_write_lock(svc, 4.0)  # > lease_s = 2: renewals fail for longer than the lease
    events = [event for event, tag, _ in ledger_events(svc.ledger) if tag == "hb"]
    assert events[:2] == ["start", "cancelled"], events
    wait_until(lambda: job_state(client, job_id) == "succeeded", 30, "the job to be rerun")
    job = client.get(f"/jobs/{job_id}").json()
    assert job["attempts"] == 2


def test_a_result_is_stored_after_a_brief_lock_not_solved_again(
    locked_db_service: Service,
) -> None:
    svc = locked_db_service
    client = svc.login("ther_a")
    patient = client.post("/patients", json={"code": "R-3", "height_m": 1.7, "body_mass_kg": 70})
    job_id = submit(client, patient.json()["id"], {"tag": "lk", "steps": 2, "hold_lock_s": 1.0})
    svc.start_worker("w-lk")
    wait_until(
        lambda: job_state(client, job_id) in ("succeeded", "failed"), 30, "the job to finish"
    )
    job = client.get(f"/jobs/{job_id}").json()
    assert (job["state"], job["attempts"]) == ("succeeded", 1), job
    assert [event for event, tag, _ in ledger_events(svc.ledger) if tag == "lk"] == [
        "start",
        "finish",
    ]
