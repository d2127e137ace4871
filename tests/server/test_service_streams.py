"""Progress streams (SSE) hold no database resources between their reads."""

from __future__ import annotations

import sqlite3
import threading
import time
from collections.abc import Iterator

import httpx
import pytest
from service_harness import Service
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
    con = sqlite3.connect(service.data_dir / "exo.sqlite")
    try:
        for _ in range(50):  # a poll's own short read may overlap one attempt
            busy, frames, done = con.execute("PRAGMA wal_checkpoint(PASSIVE)").fetchone()
            if busy == 0 and frames == done:
                break
            time.sleep(0.02)
        assert (busy, frames) == (0, done), "an open stream pins an old WAL snapshot"
    finally:
        con.close()
