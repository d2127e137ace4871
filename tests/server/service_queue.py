"""Helpers of the queue tests: the runner's ledger and waiting for job states."""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import httpx


def ledger_events(path: Path) -> list[tuple[str, str, int]]:
    """(event, tag, pid) lines written by ``service_runner``."""
    if not path.exists():
        return []
    rows = [line.split() for line in path.read_text().splitlines() if line.strip()]
    return [(event, tag, int(pid)) for event, tag, pid in rows]


def count(path: Path, event: str) -> Counter[str]:
    """How often each tag logged ``event``."""
    return Counter(tag for name, tag, _ in ledger_events(path) if name == event)


def wait_until(condition: Callable[[], bool], timeout_s: float, what: str) -> None:
    """Poll ``condition`` every 20 ms; fail naming ``what`` after ``timeout_s`` [s]."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")


def job_state(client: httpx.Client, job_id: int) -> str:
    """The job's state as the API reports it.

    A GET is idempotent, so it is sent again once on a connection the server closed as it
    was sent (uvicorn closes keep-alive connections idle for 5 s; a test that waited about
    that long on its workers once met the close: "Server disconnected without sending a
    response"), as browsers and HTTP libraries do for idempotent requests.
    """
    try:
        answer = client.get(f"/jobs/{job_id}")
    except httpx.RemoteProtocolError:
        answer = client.get(f"/jobs/{job_id}")
    return answer.raise_for_status().json()["state"]


def submit(client: httpx.Client, patient_id: int, params: dict) -> int:
    """Create a motion request; return its job id."""
    body = {"patient_id": patient_id, "type": "walk", "params": params}
    answer = client.post("/motions", json=body)
    assert answer.status_code == 201, answer.text
    return answer.json()["job_id"]
