"""Progress streams (SSE) hold no database resources between their reads."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import psycopg
import pytest
from service_harness import (
    PG_DSN,
    Service,
    assert_wal_checkpoints,
    postgres_database,
    prepare_service,
    require_postgres,
)
from service_queue import submit

STREAMS = 16  # more than the connection pool holds (5 + 10 overflow)


def _open_streams(client: httpx.Client, job_id: int, count: int) -> Iterator[threading.Event]:
    """Start ``count`` streams on threads; each event is set once its first event arrived."""
    started = []
    for _ in range(count):
        first = threading.Event()

        def follow(first: threading.Event = first) -> None:
            with client.stream("GET", f"/jobs/{job_id}/events", timeout=30) as answer:
                for line in answer.iter_lines():
                    if line.startswith("data:"):
                        first.set()

        threading.Thread(target=follow, daemon=True).start()
        started.append(first)
    yield from started


@pytest.fixture
def queued_job(service: Service) -> Iterator[tuple[httpx.Client, int]]:
    """A job that stays queued (no worker): its streams run until the test ends."""
    client = service.login("ther_a")
    patient = client.post("/patients", json={"code": "S-1", "height_m": 1.7, "body_mass_kg": 70})
    job_id = submit(client, patient.json()["id"], {"tag": "streamed"})
    yield client, job_id
    client.post(f"/jobs/{job_id}/cancel")


def test_open_streams_leave_the_connection_pool_and_the_wal_free(
    service: Service, queued_job: tuple[httpx.Client, int]
) -> None:
    client, job_id = queued_job
    for first in _open_streams(client, job_id, STREAMS):
        assert first.wait(15), "a stream sent no first event"
    started = time.monotonic()
    assert httpx.get(f"{service.url}/api/v1/health", timeout=10).status_code == 200
    assert time.monotonic() - started < 2.0, "health waited for a pooled connection"
    client.post("/patients", json={"code": "S-2", "height_m": 1.6, "body_mass_kg": 60})
    assert_wal_checkpoints(service.data_dir / "exo.sqlite", "an open stream")


def _follow_until_end(client: httpx.Client, job_id: int) -> tuple[threading.Event, threading.Event]:
    """Follow a stream on a thread: (first event arrived, stream ended cleanly by the server).

    A server error mid-stream aborts the chunked body, which httpx raises as a protocol
    error: then ``ended`` is never set.
    """
    first, ended = threading.Event(), threading.Event()

    def follow() -> None:
        with client.stream("GET", f"/jobs/{job_id}/events", timeout=30) as answer:
            for line in answer.iter_lines():
                if line.startswith("data:"):
                    first.set()
        ended.set()

    threading.Thread(target=follow, daemon=True).start()
    return first, ended


def _new_queued_job(service: Service, client: httpx.Client, code: str) -> tuple[int, int]:
    patient = client.post("/patients", json={"code": code, "height_m": 1.7, "body_mass_kg": 70})
    patient_id = patient.raise_for_status().json()["id"]
    return patient_id, submit(client, patient_id, {"tag": code})


@pytest.mark.parametrize("how", ["logout", "revocation", "unassignment"])
def test_a_stream_ends_when_its_login_ends_or_its_job_leaves_reach(
    service: Service, how: str
) -> None:
    client = service.login("ther_b")
    patient_id, job_id = _new_queued_job(service, client, f"S-{how[:3].upper()}")
    first, ended = _follow_until_end(client, job_id)
    assert first.wait(10)
    time.sleep(0.5)  # a few polls of the live stream
    assert not ended.is_set(), "the stream ended by itself"
    if how == "logout":
        assert client.post("/auth/logout").status_code == 204
    else:
        with service.login("admin") as admin:
            users = {u["username"]: u["id"] for u in admin.get("/users").json()}
            if how == "revocation":
                admin.post(f"/users/{users['ther_b']}/revoke-sessions").raise_for_status()
            else:  # the patient moves to another therapist: its job is out of ther_b's reach
                admin.put(
                    f"/patients/{patient_id}/therapists", json={"user_ids": [users["ther_a"]]}
                ).raise_for_status()
    assert ended.wait(5), f"the stream outlived the {how}"


def test_a_stream_ends_cleanly_when_its_patient_is_deleted(service: Service) -> None:
    client = service.login("ther_a")
    patient_id, job_id = _new_queued_job(service, client, "S-DEL")
    first, ended = _follow_until_end(client, job_id)
    assert first.wait(10)
    assert client.delete(f"/patients/{patient_id}").status_code == 204
    assert ended.wait(5), "the stream did not end after its job was deleted"
    time.sleep(0.5)  # an error in the stream is logged just after the body ends
    assert "Traceback" not in (service.data_dir / "server.log").read_text()


@pytest.mark.postgres
def test_a_stream_rides_out_a_lock_and_ends_cleanly_when_the_database_goes(
    tmp_path: Path,
) -> None:
    """On PostgreSQL a poll behind a migration's ACCESS EXCLUSIVE lock meets the read bound:
    the stream skips it and goes on; with the database gone the stream ends, and requests
    answer 503 ``database_unavailable``."""
    require_postgres()
    with postgres_database() as url:
        service = prepare_service(tmp_path, url, postgres_read_lock_timeout_ms="200")
        service.start_server()
        try:
            client = service.login("ther_a")
            _, job_id = _new_queued_job(service, client, "S-PGL")
            first, ended = _follow_until_end(client, job_id)
            assert first.wait(10)
            dsn = url.replace("postgresql+psycopg://", "postgresql://")
            with psycopg.connect(dsn) as holder:  # a migration's ALTER TABLE jobs, say
                holder.execute("LOCK TABLE jobs IN ACCESS EXCLUSIVE MODE")
                time.sleep(1.0)  # several polls meet the 0.2 s bound
                holder.rollback()
            time.sleep(0.3)
            assert not ended.is_set(), "the stream ended at the lock"
            log = (tmp_path / "server.log").read_text()
            assert f"job {job_id}'s event stream skips a poll" in log

            _, gone_job_id = _new_queued_job(service, client, "S-PGD")
            first, ended = _follow_until_end(client, gone_job_id)
            assert first.wait(10)
            with psycopg.connect(PG_DSN, autocommit=True) as admin:
                admin.execute(f'DROP DATABASE "{url.rsplit("/", 1)[1]}" WITH (FORCE)')
            assert ended.wait(10), "the stream did not end cleanly without its database"
            answer = httpx.get(f"{service.url}/api/v1/health", timeout=10)
            assert answer.status_code == 503, answer.text
            assert answer.json()["code"] == "database_unavailable"
            assert answer.headers["Retry-After"] == "5"
            time.sleep(0.5)  # an error in the stream is logged just after the body ends
            log = (tmp_path / "server.log").read_text()
            assert f"job {gone_job_id}'s event stream ends" in log
            assert "Traceback" not in log
        finally:
            service.stop()
