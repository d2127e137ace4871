"""The hardware supervisor on the simulated robot: loop timing, tracking error, stop latency.

1. In process (the real ``Supervisor``: master, simulated drives, engine, pacing): the
   default sit at 250, 500 and 1000 Hz, with the loop's achieved period median / p99 / max
   and missed deadlines during the motion; then sit, stand and walk at ``--rate`` with the
   tracking error per actuator (RMS and max of measured - reference position).
2. Over HTTP (``exo up`` on a temporary data folder, the supervisor process it runs): the
   stop latency from sending ``POST /sessions/{id}/stop`` to the loop's first frames after
   it (both on this machine's monotonic clock), p50 / p99 over ``--stops`` stops.

    python bench/supervisor.py [--stops 200] [--rate 250] [--skip-http] [--skip-loop]
"""

from __future__ import annotations

import argparse
import itertools
import logging
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np

from hardware.canbus.settings import CanSettings
from hardware.motion import build_setpoints
from hardware.supervisor.settings import RobotConfiguration, SupervisorSettings
from hardware.supervisor.supervisor import Refused, Supervisor
from solver.model import build_model
from solver.ocp import build_problem, parse_params, solve

_PREFIX = itertools.count()


def _run_motion(kind: str, traj, rate_hz: float) -> tuple[object, dict]:
    """One motion on a fresh simulated robot: (pacing stats, per-actuator tracking error)."""
    exo = build_model()
    table = build_setpoints(exo, traj, rate_hz)
    can = CanSettings.default().with_rate(rate_hz).with_channel_prefix(f"bench{next(_PREFIX)}-")
    supervisor = Supervisor(RobotConfiguration(can, SupervisorSettings()), table.position[0])
    try:
        supervisor.configure()
        try:
            supervisor.arm(1, table, "bench")
        except Refused as refused:
            failed = {k: v for k, v in refused.details.get("checks", {}).items() if not v["passed"]}
            return None, {"refused": f"{refused.code}: {failed}"}
        supervisor.heartbeat(1)
        supervisor.start(1, "bench")
        deadline = time.perf_counter() + table.duration_s + 10
        while supervisor.lifecycle.state.value not in ("holding", "fault"):
            supervisor.heartbeat(1)
            if time.perf_counter() > deadline:
                break
            time.sleep(0.05)
        state, faults = supervisor.lifecycle.state.value, supervisor.status()["faults"]
        supervisor.release("bench") if state == "holding" else None
    finally:
        supervisor.close()
    rows_ref, rows_meas = [], []
    while not supervisor.batches.empty():
        batch = supervisor.batches.get()
        rows_ref.append(batch.reference)
        rows_meas.append(batch.measured)
    n = len(table.actuator_names)
    error = np.vstack(rows_meas)[:, :n] - np.vstack(rows_ref)[:, :n]
    tracking = {
        name: (float(np.sqrt(np.mean(error[:, i] ** 2))), float(np.abs(error[:, i]).max()))
        for i, name in enumerate(table.actuator_names)
    }
    return supervisor.pacing, {"state": state, "faults": faults, "tracking": tracking}


def loop_and_tracking(rate_hz: float) -> None:
    """Part 1 (module docstring)."""
    exo = build_model()
    motions = {
        kind: solve(build_problem(exo, parse_params(kind, {})), "fddp")
        for kind in ("sit", "stand", "walk")
    }
    print("Loop timing during the default sit (in process, simulated robot)")
    print("  rate     period median    p99      max    missed")
    for rate in (250.0, 500.0, 1000.0):
        stats, _ = _run_motion("sit", motions["sit"], rate)
        median, p99, peak = (
            x * 1e6 for x in (stats.period_median_s, stats.period_p99_s, stats.period_max_s)
        )
        print(
            f"  {rate:6.0f} Hz  {median:8.0f} us {p99:8.0f} us {peak:8.0f} us  "
            f"{stats.missed_share:6.2%}  (realtime={stats.realtime}, "
            f"latency 0 us={stats.low_latency})"
        )
    print(f"\nTracking error at {rate_hz:g} Hz, measured - reference actuator position")
    for kind, traj in motions.items():
        _, result = _run_motion(kind, traj, rate_hz)
        if "refused" in result:
            print(f"  {kind}: not armed, {result['refused']}")
            continue
        worst = sorted(result["tracking"].items(), key=lambda kv: -kv[1][1])[:4]
        faults = [f["code"] for f in result["faults"]]
        print(f"  {kind}: ended {result['state']}, faults {faults or 'none'}")
        for name, (rms, peak) in worst:
            unit = "mm" if "knee" in name or "spine" in name else "mrad"
            print(f"    {name:22s} rms {rms * 1e3:6.2f} {unit}   max {peak * 1e3:6.2f} {unit}")


def _exo_up(data_dir: Path) -> tuple[subprocess.Popen, str, str]:
    process = subprocess.Popen(
        [sys.executable, "-m", "server.cli", "up", "--port", "0", "--data-dir", str(data_dir)],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    url = password = None
    for line in process.stdout:
        if m := re.search(r"service at (http://\S+)", line):
            url = m.group(1)
        if m := re.search(r"one-time password: (\S+)", line):
            password = m.group(1)
        if url and password:
            return process, url, password
    raise RuntimeError("exo up did not start")


def _login(url: str, username: str, password: str) -> httpx.Client:
    client = httpx.Client(base_url=f"{url}/api/v1", timeout=120)
    token = client.post("/auth/login", json={"username": username, "password": password})
    client.headers["Authorization"] = f"Bearer {token.raise_for_status().json()['access_token']}"
    return client


def _armed_session(url: str, password: str) -> tuple[httpx.Client, int]:
    """admin -> therapist -> patient -> sit (real solver) -> approval -> session -> armed."""
    admin = _login(url, "admin", password)
    new = {"current_password": password, "new_password": "bench-admin-pass-1"}
    admin.post("/auth/password", json=new).raise_for_status()
    admin = _login(url, "admin", "bench-admin-pass-1")
    user = {"username": "bench", "password": "bench-therapist-1", "role": "therapist"}
    admin.post("/users", json=user).raise_for_status()
    client = _login(url, "bench", "bench-therapist-1")
    patient = {"code": "BENCH-1", "height_m": 1.6, "body_mass_kg": 50.0}
    patient_id = client.post("/patients", json=patient).raise_for_status().json()["id"]
    motion = {"patient_id": patient_id, "type": "sit", "params": {}}
    job_id = client.post("/motions", json=motion).raise_for_status().json()["job_id"]
    while (job := client.get(f"/jobs/{job_id}").json())["state"] not in ("succeeded", "failed"):
        time.sleep(0.2)
    trajectory = client.get(f"/trajectories/{job['trajectory_id']}").json()
    approval = {"content_hash": trajectory["content_hash"]}
    client.post(f"/trajectories/{trajectory['id']}/approval", json=approval).raise_for_status()
    session = {"trajectory_id": trajectory["id"]}
    session_id = client.post("/sessions", json=session).raise_for_status().json()["id"]
    while client.get("/supervisor").status_code != 200:
        time.sleep(0.5)
    client.post(f"/sessions/{session_id}/arm").raise_for_status()
    return client, session_id


def stop_latency(stops: int) -> None:
    """Part 2 (module docstring): stops sent to an armed robot (the loop holding the start)
    take the same path as stops of a running motion."""
    with tempfile.TemporaryDirectory() as tmp:
        process, url, password = _exo_up(Path(tmp))
        try:
            client, session_id = _armed_session(url, password)
            latencies = []
            for _ in range(stops):
                sent = time.perf_counter()
                client.post(f"/sessions/{session_id}/stop").raise_for_status()
                while True:
                    last = client.get("/supervisor").json().get("last_stop")
                    if last and last["requested_at_s"] >= sent:
                        latencies.append(last["sent_at_s"] - sent)
                        break
            latencies.sort()
            p99 = latencies[int(0.99 * (len(latencies) - 1))]
            print(
                f"\nStop latency, HTTP request to the first frames after it, {stops} stops: "
                f"p50 {statistics.median(latencies) * 1e3:.2f} ms, p99 {p99 * 1e3:.2f} ms, "
                f"max {latencies[-1] * 1e3:.2f} ms (aim: p99 <= 20 ms)"
            )
        finally:
            process.send_signal(signal.SIGTERM)
            process.wait(30)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rate", type=float, default=250.0)
    parser.add_argument("--stops", type=int, default=200)
    parser.add_argument("--skip-http", action="store_true", help="without part 2")
    parser.add_argument("--skip-loop", action="store_true", help="without part 1")
    args = parser.parse_args()
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    logging.getLogger("canopen").setLevel(logging.WARNING)  # not its INFO per SDO transfer
    print(f"load average at the start: {os.getloadavg()[0]:.2f}")
    if not args.skip_loop:
        loop_and_tracking(args.rate)
    if not args.skip_http:
        stop_latency(args.stops)


if __name__ == "__main__":
    main()
