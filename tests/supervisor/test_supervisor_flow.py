"""The whole chain over real HTTP: patient -> motion (real solver) -> approval -> session ->
pre-flight -> arm -> start -> completed on the simulated robot in the supervisor process;
stops by any role, the console heartbeat, and a supervisor killed with SIGKILL mid-motion."""

from __future__ import annotations

import contextlib
import json
import signal
import struct
import threading
import time
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import can
import httpx
import numpy as np
import pytest
from service_harness import Heartbeat, Service, assert_wal_checkpoints, prepare_service

from server.api.routes.supervisor import ARM_TIMEOUT_S, TELEMETRY_RECHECK_S
from server.settings import DEFAULT_JOB_RUNNER
from solver.ocp import parse_params

pytestmark = pytest.mark.slow
PATIENT = {"height_m": 1.60, "body_mass_kg": 50.0}  # the default sit has margin for them
# These tests check the flow, on a shared 2-core machine: the console heartbeat goes over
# HTTP every 0.25 s and a request took seconds at load average 11, so the console gets 5 s
# instead of 1 s; a solve of the next motion beside a holding loop delayed cycles by
# 44-47 ms and froze the loop for 50 ms at load average 11-13, so the loop gets 0.2 s
# instead of 40 ms (deadline) and 50 ms (watchdog), with the drives' connection-loss time
# above it (0x6007: 250 ms instead of 50 ms). tests/supervisor/test_safety.py and
# test_watchdog.py test each reaction at its default on virtual time.
SUPERVISOR = {"console_timeout_s": 5.0, "deadline_budget_s": 0.2, "watchdog_window_s": 0.2}
CAN_KEYS = {"rpdo_timeout_ms": 250}


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Service]:
    svc = prepare_service(
        tmp_path_factory.mktemp("sup"), job_runner=DEFAULT_JOB_RUNNER, lease_s="30"
    )
    svc.start_server()
    svc.start_worker("sup-worker")
    svc.start_supervisor(can_keys=CAN_KEYS, **SUPERVISOR)
    yield svc
    svc.stop()


def _plan(
    client: httpx.Client, patient_id: int, kind: str, params: dict[str, Any]
) -> dict[str, Any]:
    """A motion planned by the real solver through the queue, validated and approved."""
    answer = client.post(
        "/motions", json={"patient_id": patient_id, "type": kind, "params": params}
    )
    assert answer.status_code == 201, answer.text
    request = answer.json()
    deadline = time.monotonic() + 600
    while (job := client.get(f"/jobs/{request['job_id']}").json())["state"] not in (
        "succeeded",
        "failed",
    ):
        assert time.monotonic() < deadline
        time.sleep(0.2)
    assert job["state"] == "succeeded", job
    trajectory = client.get(f"/trajectories/{job['trajectory_id']}").json()
    assert trajectory["validation_passed"]
    client.post(
        f"/trajectories/{trajectory['id']}/approval",
        json={"content_hash": trajectory["content_hash"]},
    ).raise_for_status()
    return {**trajectory, "motion": request}


@pytest.fixture(scope="module")
def sit(service: Service) -> dict[str, Any]:
    """One sit planned by the real solver for the patient, approved once."""
    with service.login("ther_a") as client:
        patient = client.post("/patients", json={"code": "SUP-1", **PATIENT}).json()
        return _plan(client, patient["id"], "sit", {})


def _session(client: httpx.Client, trajectory: dict[str, Any]) -> int:
    answer = client.post("/sessions", json={"trajectory_id": trajectory["id"]})
    assert answer.status_code == 201, answer.text
    return answer.json()["id"]


def _wait_state(client: httpx.Client, states: set[str], timeout_s: float) -> dict[str, Any]:
    deadline = time.monotonic() + timeout_s
    while (status := client.get("/supervisor").json())["state"] not in states:
        assert time.monotonic() < deadline, status
        time.sleep(0.05)
    return status


def _telemetry(client: httpx.Client, session_id: int, samples: int) -> list[dict[str, Any]]:
    """The first ``samples`` events of the session's telemetry stream."""
    events = []
    started = time.monotonic()
    with client.stream("GET", f"/sessions/{session_id}/telemetry", timeout=10) as stream:
        assert stream.headers["content-type"].startswith("text/event-stream")
        for line in stream.iter_lines():
            if line.startswith("data:"):
                events.append(json.loads(line[5:]))
                if len(events) == samples:
                    break
    assert time.monotonic() - started < 10.0  # 20 Hz is sent; bench/supervisor.py times it
    return events


def _fresh_robot(service: Service, **supervisor: float) -> None:
    """A new supervisor process: the simulated robot powered up standing again."""
    service.stop_supervisor()
    service.start_supervisor(can_keys=CAN_KEYS, **{**SUPERVISOR, **supervisor})


def test_a_sit_runs_to_completion_and_is_recorded(service: Service, sit: dict) -> None:
    _fresh_robot(service)
    with service.login("ther_a") as client:
        session_id = _session(client, sit)
        report = client.post(f"/sessions/{session_id}/preflight", timeout=ARM_TIMEOUT_S).json()
        assert report["passed"], {k: v for k, v in report["checks"].items() if not v["passed"]}
        armed = client.post(f"/sessions/{session_id}/arm", timeout=ARM_TIMEOUT_S)
        assert armed.status_code == 200, armed.text
        assert client.get("/supervisor").json()["state"] == "armed"
        with Heartbeat(client, session_id):
            started = client.post(f"/sessions/{session_id}/start")
            assert started.status_code == 200, started.text
            telemetry = _telemetry(client, session_id, samples=10)
            _wait_state(client, {"holding", "fault"}, 60)
        assert {t["state"] for t in telemetry} <= {"active", "holding"}
        assert len(telemetry[-1]["measured"]) == len(telemetry[-1]["reference"]) == 20
        status = client.get("/supervisor").json()
        assert status["state"] == "holding" and status["faults"] == [], status
        deadline = time.monotonic() + 10
        while (session := client.get(f"/sessions/{session_id}").json())["state"] == "running":
            assert time.monotonic() < deadline
            time.sleep(0.1)
        assert session["state"] == "completed" and session["end_reason"] == "completed"
        logs = client.get(f"/sessions/{session_id}/logs", params={"limit": 500}).json()
        blf = client.get(f"/sessions/{session_id}/can-log")
        assert blf.status_code == 200 and blf.content[:4] == b"LOGG"  # a BLF file
    rows = [row for b in logs["batches"] for row in zip(b["reference"], b["measured"], strict=True)]
    channels = logs["batches"][0]["channels"]
    assert "right_knee_actuator.position" in channels
    reference = np.array([r for r, _ in rows])
    measured = np.array([m for _, m in rows])
    duration_s = parse_params("sit", {}).duration_s
    assert len(rows) == pytest.approx(duration_s * 250, abs=3)  # every cycle of the motion
    error = np.abs(reference - measured)[:, : len(channels) // 3]  # positions
    knee = channels.index("right_knee_actuator.position")
    assert error[:, knee].max() < 0.015  # m: within the tracking tolerance


def test_stop_is_never_refused_to_any_role_and_holds_the_patient(
    service: Service, sit: dict
) -> None:
    _fresh_robot(service)
    with service.login("ther_a") as client, service.login("engineer") as engineer:
        session_id = _session(client, sit)
        client.post(f"/sessions/{session_id}/arm", timeout=ARM_TIMEOUT_S).raise_for_status()
        with Heartbeat(client, session_id):
            client.post(f"/sessions/{session_id}/start").raise_for_status()
            time.sleep(0.8)
            assert client.get("/supervisor").json()["state"] == "active"
            stopped = engineer.post(f"/sessions/{session_id}/stop")
            assert stopped.status_code == 200, stopped.text
            _wait_state(client, {"holding"}, 5)
        deadline = time.monotonic() + 10
        while (session := client.get(f"/sessions/{session_id}").json())["state"] == "running":
            assert time.monotonic() < deadline
            time.sleep(0.1)
        assert session["state"] == "aborted"
        assert session["end_reason"].startswith("operator_stop by engineer")
        assert "stop category 2" in session["end_reason"]
        # a stopped session is never run again
        again = client.post(f"/sessions/{session_id}/arm", timeout=ARM_TIMEOUT_S)
        assert again.status_code == 409 and again.json()["code"] == "session_aborted"


def test_a_lost_console_heartbeat_stops_the_motion(service: Service, sit: dict) -> None:
    _fresh_robot(service, console_timeout_s=1.0)  # the default; no heartbeat is sent here
    with service.login("ther_a") as client:
        session_id = _session(client, sit)
        client.post(f"/sessions/{session_id}/arm", timeout=ARM_TIMEOUT_S).raise_for_status()
        client.post(f"/sessions/{session_id}/heartbeat").raise_for_status()
        client.post(f"/sessions/{session_id}/start").raise_for_status()  # then: no heartbeat
        status = _wait_state(client, {"holding"}, 10)
        assert [f["code"] for f in status["faults"]] == ["console_heartbeat_lost"]


def test_only_the_patients_therapist_arms(service: Service, sit: dict) -> None:
    with service.login("ther_a") as client, service.login("ther_b") as other:
        session_id = _session(client, sit)
        assert other.post(f"/sessions/{session_id}/arm").status_code == 404
        assert other.post(f"/sessions/{session_id}/preflight").status_code == 404
    with service.login("engineer") as engineer:
        assert engineer.post(f"/sessions/{session_id}/arm").status_code == 403


def test_telemetry_ends_when_its_login_ends(service: Service, sit: dict) -> None:
    """A logged-out (or revoked, or deactivated) login stops receiving the patient's robot
    within the stream's re-check period; the open stream holds no read snapshot."""
    with service.login("ther_a") as owner:
        session_id = _session(owner, sit)
    with service.login("ther_a") as watcher:
        samples: list[str] = []
        ended = threading.Event()

        def follow() -> None:
            with watcher.stream("GET", f"/sessions/{session_id}/telemetry", timeout=30) as s:
                samples.extend(line for line in s.iter_lines() if line.startswith("data:"))
            ended.set()

        threading.Thread(target=follow, daemon=True).start()
        time.sleep(2 * TELEMETRY_RECHECK_S)  # the live login passes its re-checks
        assert not ended.is_set(), "the stream ended by itself"
        owner = service.login("ther_a")  # a write while the stream runs, then a checkpoint
        owner.post("/patients", json={"code": "SUP-TEL", **PATIENT}).raise_for_status()
        owner.close()
        assert_wal_checkpoints(service.data_dir / "exo.sqlite", "the telemetry stream")
        assert watcher.post("/auth/logout").status_code == 204
        assert ended.wait(TELEMETRY_RECHECK_S + 4), "the stream outlived the logout"
    assert len(samples) >= 10


def test_a_supervisor_killed_mid_motion_loses_at_most_a_batch(service: Service, sit: dict) -> None:
    _fresh_robot(service)
    with service.login("ther_a") as client:
        session_id = _session(client, sit)
        armed = client.post(f"/sessions/{session_id}/arm", timeout=ARM_TIMEOUT_S)
        assert armed.status_code == 200, (armed.text, client.get("/supervisor").json())
        with Heartbeat(client, session_id):
            client.post(f"/sessions/{session_id}/start").raise_for_status()
            ran_s = _motion_time(client, session_id, 0.8)
            service.stop_supervisor(signal.SIGKILL)
        service.start_supervisor(can_keys=CAN_KEYS, **SUPERVISOR)
        session = client.get(f"/sessions/{session_id}").json()
        assert session["state"] == "aborted"
        assert "restarted" in session["end_reason"]
        logs = client.get(f"/sessions/{session_id}/logs", params={"limit": 500}).json()
    rows = sum(len(b["reference"]) for b in logs["batches"])
    # all but the batch being filled and one still queued (batches of 0.1 s at 250 Hz)
    assert rows >= (ran_s - 0.2) * 250
    blf = Path(service.data_dir) / "can" / f"session-{session_id}.blf"
    assert blf.exists()
    # readable up to its last flushed container (SIGKILL leaves no end marker)
    frames = 0
    with contextlib.suppress(struct.error, zlib.error, EOFError):
        for _message in can.LogReader(str(blf)):
            frames += 1
    assert frames > 1000


def _run(
    client: httpx.Client, trajectory: dict[str, Any], stop_at_s: float | None = None
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Run ``trajectory`` in a new session (stopped ``stop_at_s`` [s] into the motion);
    the session when it has ended, and its logs."""
    session_id = _session(client, trajectory)
    # building the set-point table takes seconds (minutes on a loaded machine)
    report = client.post(f"/sessions/{session_id}/preflight", timeout=ARM_TIMEOUT_S).json()
    assert report["passed"], {k: v for k, v in report["checks"].items() if not v["passed"]}
    armed = client.post(f"/sessions/{session_id}/arm", timeout=ARM_TIMEOUT_S)
    assert armed.status_code == 200, (armed.text, client.get("/supervisor").json())
    with Heartbeat(client, session_id):
        started = client.post(f"/sessions/{session_id}/start")
        assert started.status_code == 200, (started.text, client.get("/supervisor").json())
        if stop_at_s is not None:
            _motion_time(client, session_id, stop_at_s)
            client.post(f"/sessions/{session_id}/stop").raise_for_status()
        _wait_state(client, {"holding", "fault"}, 60)
    deadline = time.monotonic() + 10
    while (session := client.get(f"/sessions/{session_id}").json())["state"] == "running":
        assert time.monotonic() < deadline
        time.sleep(0.1)
    logs = client.get(f"/sessions/{session_id}/logs", params={"limit": 500}).json()
    return session, logs


def _motion_time(client: httpx.Client, session_id: int, at_least_s: float) -> float:
    """Wait until the running motion is ``at_least_s`` [s] along (telemetry); its time [s]."""
    with client.stream("GET", f"/sessions/{session_id}/telemetry", timeout=30) as stream:
        for line in stream.iter_lines():
            if line.startswith("data:"):
                t_s = json.loads(line[5:]).get("t_s", 0.0)
                if t_s >= at_least_s:
                    return t_s
    raise AssertionError(f"the motion did not reach {at_least_s} s")


def _knee_lag_m(logs: dict[str, Any]) -> float:
    """Largest |reference - measured| of the right knee actuator [m] over a session."""
    channels = logs["batches"][0]["channels"]
    knee = channels.index("right_knee_actuator.position")
    return max(
        abs(r[knee] - m[knee])
        for b in logs["batches"]
        for r, m in zip(b["reference"], b["measured"], strict=True)
    )


# The patient's walk needs body-weight support: `exo feasibility walk --wearer-height 1.6
# --wearer-mass 50` gives at least 0.24 (the stance knee actuator's Table I force). At 0.3
# right_ankle_motor_3 peaks at 80 % of its 28 Nm in the plan and 88 % in the simulated
# robot, which carries 1.1 x the planned load. (It saturated once, mid-walk, when the
# simulator applied each pose's load a cycle before the feed-forward of that pose reached
# the drive; `test_a_load_step_with_its_feed_forward_moves_no_axis`.)
WALK = {"start": "measured", "body_weight_support": 0.3}


def _after_two_steps_s() -> float:
    """Motion time [s] a little into the support phase after the second step, when the feet
    are side by side again (each step advances one foot by step_length_m)."""
    walk = parse_params("walk", {})
    return 2 * (walk.support_duration_s + walk.swing_duration_s) + walk.load_transfer_s


def test_motions_chain_from_the_measured_pose_and_return_to_standing_after_a_stop(
    service: Service, sit: dict
) -> None:
    """sit -> stand from where the sit ended -> walk -> a walk stopped after its second step
    -> a return to standing from the held pose, on one simulated robot without a reset, each
    planned from the pose the robot measured."""
    _fresh_robot(service)
    patient_id = sit["patient_id"]
    with service.login("ther_a") as client:
        powered_on = client.get("/supervisor/pose").json()  # standing
        session, sit_logs = _run(client, sit)
        assert session["state"] == "completed", session["end_reason"]
        pose = client.get("/supervisor/pose").json()
        assert sorted(pose["soles_in_contact"]) == ["left_sole", "right_sole"]
        stand = _plan(client, patient_id, "stand", {"start": "measured"})
        planned = stand["motion"]["params"]["start_joints_rad"]
        # the pose the API read when it planned (the servo moves the held pose by microns)
        assert planned == pytest.approx(list(pose["joints"].values()), abs=1e-3)
        session, stand_logs = _run(client, stand)
        assert session["state"] == "completed", session["end_reason"]
        stand_blf = Path(service.data_dir) / "can" / f"session-{session['id']}.blf"

        walk = _plan(client, patient_id, "walk", WALK)
        session, walk_logs = _run(client, walk)
        assert session["state"] == "completed", session["end_reason"]
        # the knee lags most while standing up (the paper's Fig. 8; sim_load_scale 1.1)
        print(
            f"knee lag: sit {_knee_lag_m(sit_logs) * 1e3:.2f} mm, "
            f"stand {_knee_lag_m(stand_logs) * 1e3:.2f} mm, "
            f"walk {_knee_lag_m(walk_logs) * 1e3:.2f} mm"
        )

        stopped_walk = _plan(client, patient_id, "walk", WALK)
        session, _ = _run(client, stopped_walk, stop_at_s=_after_two_steps_s())
        assert session["state"] == "aborted" and "operator_stop" in session["end_reason"]
        held = client.get("/supervisor/pose").json()
        assert sorted(held["soles_in_contact"]) == ["left_sole", "right_sole"]
        back = _plan(client, patient_id, "stand", {"start": "measured"})
        session, _ = _run(client, back)
        assert session["state"] == "completed", session["end_reason"]
        standing = client.get("/supervisor/pose").json()
    # a session armed from holding records its own CAN traffic (closed by the next arm)
    assert sum(1 for _ in can.LogReader(str(stand_blf))) > 1.5 * 250 * 20
    # the stop held the patient mid-walk; the return brought them back to standing
    assert max(abs(held["joints"][j] - standing["joints"][j]) for j in held["joints"]) > 0.005
    assert abs(standing["joints"]["right_knee"] - powered_on["joints"]["right_knee"]) < 0.01
    worst = max(abs(v - powered_on["joints"][j]) for j, v in standing["joints"].items())
    assert worst < 0.03  # [m or rad]: the stand's posture error, not the stopped walk's pose
