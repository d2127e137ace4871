"""The therapist's whole flow over HTTP, shared by the test-runner and real-solver tests."""

from __future__ import annotations

import hashlib
import json
import time
from typing import Any

import httpx

TERMINAL = {"succeeded", "failed", "cancelled"}


def wait_for_job(client: httpx.Client, job_id: int, timeout_s: float) -> dict[str, Any]:
    """Poll ``GET /jobs/{id}`` until the job is terminal; fail after ``timeout_s`` [s]."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        job = client.get(f"/jobs/{job_id}").raise_for_status().json()
        if job["state"] in TERMINAL:
            return job
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} not finished after {timeout_s} s: {job}")


def read_events(client: httpx.Client, job_id: int, timeout_s: float) -> list[tuple[str, dict]]:
    """All server-sent events of a job's stream, until the server ends it."""
    events: list[tuple[str, dict]] = []
    name = None
    with client.stream("GET", f"/jobs/{job_id}/events", timeout=timeout_s) as answer:
        assert answer.status_code == 200
        assert answer.headers["content-type"].startswith("text/event-stream")
        for line in answer.iter_lines():
            if line.startswith("event:"):
                name = line.split(":", 1)[1].strip()
            elif line.startswith("data:"):
                events.append((name, json.loads(line.split(":", 1)[1])))
    return events


def solve_flow(
    client: httpx.Client, code: str, motion: dict[str, Any], *, timeout_s: float
) -> dict[str, Any]:
    """patient -> motion request -> job (with its progress stream) -> trajectory; returns
    the objects created, asserting each step's contract."""
    patient = client.post("/patients", json={"code": code, "height_m": 1.74, "body_mass_kg": 71.5})
    assert patient.status_code == 201, patient.text
    patient = patient.json()
    assert {"id", "code", "height_m", "body_mass_kg"} <= patient.keys()

    request = client.post("/motions", json={"patient_id": patient["id"], **motion})
    assert request.status_code == 201, request.text
    request = request.json()
    assert request["job_id"] and request["patient_id"] == patient["id"]

    events = read_events(client, request["job_id"], timeout_s)
    assert events[-1][0] == "state" and events[-1][1]["state"] == "succeeded", events[-1]
    job = wait_for_job(client, request["job_id"], timeout_s)
    assert {"id", "state", "progress", "error", "trajectory_id"} <= job.keys()
    assert job["state"] == "succeeded" and job["error"] is None

    trajectory = client.get(f"/trajectories/{job['trajectory_id']}").raise_for_status().json()
    assert trajectory["approved"] is False
    assert {"converged", "iterations", "solve_time_s", "cost", "backend"} <= trajectory[
        "summary"
    ].keys()
    assert "passed" in trajectory["validation"]
    series = client.get(f"/trajectories/{trajectory['id']}/series").raise_for_status().json()
    assert series["series"] and all(isinstance(v, list) for v in series["series"].values())
    file = client.get(f"/trajectories/{trajectory['id']}/file")
    assert file.status_code == 200
    assert hashlib.sha256(file.content).hexdigest() == trajectory["content_hash"]
    assert file.headers["x-content-sha256"] == trajectory["content_hash"]
    return {
        "patient": patient,
        "request": request,
        "job": job,
        "events": events,
        "trajectory": trajectory,
    }


def approve_and_schedule(client: httpx.Client, trajectory: dict[str, Any]) -> dict[str, Any]:
    """approval -> session for a trajectory that passed validation; returns both."""
    approval = client.post(
        f"/trajectories/{trajectory['id']}/approval",
        json={"content_hash": trajectory["content_hash"]},
    )
    assert approval.status_code == 201, approval.text
    assert client.get(f"/trajectories/{trajectory['id']}").json()["approved"] is True

    session = client.post("/sessions", json={"trajectory_id": trajectory["id"]})
    assert session.status_code == 201, session.text
    session = session.json()
    assert session["state"] == "scheduled" and session["patient_id"] == trajectory["patient_id"]
    listed = client.get("/sessions", params={"patient_id": trajectory["patient_id"]}).json()
    assert [s["id"] for s in listed] == [session["id"]]
    return {"approval": approval.json(), "session": session}


def run_flow(
    client: httpx.Client, code: str, motion: dict[str, Any], *, timeout_s: float
) -> dict[str, Any]:
    """The whole flow, patient to scheduled session."""
    solved = solve_flow(client, code, motion, timeout_s=timeout_s)
    return solved | approve_and_schedule(client, solved["trajectory"])
