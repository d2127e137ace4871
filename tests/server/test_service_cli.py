"""``exo up`` and ``exo user add`` as a user runs them (real processes, real signals)."""

from __future__ import annotations

import os
import re
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from service_harness import HERE, TEST_PARAMS_CHECKER, TEST_RUNNER

pytestmark = pytest.mark.slow


def _env(data_dir: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("EXO_")}
    env.pop("DATABASE_URL", None)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(HERE), env.get("PYTHONPATH")]))
    env["EXO_JOB_RUNNER"] = TEST_RUNNER
    env["EXO_PARAMS_CHECKER"] = TEST_PARAMS_CHECKER
    env["EXO_WORKER_POLL_S"] = "0.05"
    env.update({f"EXO_{key.upper()}": value for key, value in extra.items()})
    return env


def _exo(*args: str, data_dir: Path, stdin: str = "") -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "server.cli", *args, "--data-dir", str(data_dir)],
        input=stdin,
        capture_output=True,
        text=True,
        env=_env(data_dir),
        timeout=60,
    )


def _children(pid: int) -> list[int]:
    """Child processes of ``pid``, whichever of its threads started them."""
    tasks = Path(f"/proc/{pid}/task").glob("*/children")
    return [int(child) for path in tasks for child in path.read_text().split()]


def _child(pid: int, module: str) -> int:
    """The one child process of ``pid`` running ``python -m module``."""
    found = [
        child
        for child in _children(pid)
        if module in Path(f"/proc/{child}/cmdline").read_bytes().decode().split("\0")
    ]
    assert len(found) == 1, f"children running {module}: {found}"
    return found[0]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"


STDERR_FILE = "up.stderr"


def _start_up(data_dir: Path, **extra_env: str) -> tuple[subprocess.Popen[str], str, str | None]:
    process = subprocess.Popen(
        [sys.executable, "-m", "server.cli", "up", "--port", "0", "--data-dir", str(data_dir)],
        stdout=subprocess.PIPE,
        stderr=(data_dir / STDERR_FILE).open("w"),  # the children's too
        text=True,
        env=_env(data_dir, **extra_env),
        start_new_session=True,
    )
    lines = []
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        lines.append(line)
        if line.startswith("Stop with Ctrl-C") or not line:
            break
    text = "".join(lines)
    url = re.search(r"service at (http://\S+)", text)
    assert url, text
    password = re.search(r"one-time password: (\S+)", text)
    return process, url.group(1), password.group(1) if password else None


@pytest.mark.parametrize(
    "stop_signal",
    [signal.SIGTERM, signal.SIGINT, signal.SIGHUP],
    ids=["sigterm", "ctrl-c", "terminal-closed"],
)
def test_up_migrates_serves_runs_a_worker_and_stops_cleanly(
    tmp_path: Path, stop_signal: signal.Signals
) -> None:
    process, url, password = _start_up(tmp_path)
    try:
        assert password and len(password) >= 12
        api = f"{url}/api/v1"
        login = httpx.post(f"{api}/auth/login", json={"username": "admin", "password": password})
        assert login.json()["password_change_required"] is True
        headers = {"Authorization": f"Bearer {login.json()['access_token']}"}
        new = "admin-chose-this-one"
        assert (
            httpx.post(
                f"{api}/auth/password",
                headers=headers,
                json={"current_password": password, "new_password": new},
            ).status_code
            == 204
        )
        therapist = {"username": "t.one", "password": "therapist-secret", "role": "therapist"}
        assert httpx.post(f"{api}/users", headers=headers, json=therapist).status_code == 201
        credentials = {"username": "t.one", "password": "therapist-secret"}
        token = httpx.post(f"{api}/auth/login", json=credentials).json()["access_token"]
        auth = {"Authorization": f"Bearer {token}"}
        patient = httpx.post(
            f"{api}/patients",
            headers=auth,
            json={"code": "UP-1", "height_m": 1.7, "body_mass_kg": 65},
        ).json()
        job_id = httpx.post(
            f"{api}/motions", headers=auth, json={"patient_id": patient["id"], "type": "sit"}
        ).json()["job_id"]
        deadline = time.monotonic() + 20
        while httpx.get(f"{api}/jobs/{job_id}", headers=auth).json()["state"] != "succeeded":
            assert time.monotonic() < deadline, "the worker of exo up did not run the job"
            time.sleep(0.1)
        worker = _child(process.pid, "server.cli.worker")
        supervisor = _child(process.pid, "server.cli.supervisor")
        if stop_signal != signal.SIGTERM:  # a terminal's Ctrl-C or hangup: the whole group
            os.killpg(process.pid, stop_signal)
        else:
            process.send_signal(signal.SIGTERM)
        assert process.wait(20) == 0
        assert not _alive(worker) and not _alive(supervisor)
        # every child stopped by exo up, none by the signal itself: no traceback of an
        # interrupted process (the supervisor's builder pool), no restart announced
        stderr = (tmp_path / STDERR_FILE).read_text()
        assert "Traceback" not in stderr and "restarting" not in stderr, stderr
        assert "Finished server process" in stderr
    finally:
        if process.poll() is None:
            process.kill()


def test_up_on_an_existing_database_prints_no_password(tmp_path: Path) -> None:
    assert (
        _exo(
            "user",
            "add",
            "first",
            "--role",
            "admin",
            data_dir=tmp_path,
            stdin="a-sufficient-password\n",
        ).returncode
        == 0
    )
    process, url, password = _start_up(tmp_path)
    try:
        assert password is None
        assert httpx.get(f"{url}/api/v1/health").json()["status"] == "ok"
    finally:
        process.send_signal(signal.SIGTERM)
        assert process.wait(20) == 0


def test_up_holds_the_cpu_latency_request_while_it_serves(tmp_path: Path) -> None:
    # a plain file in place of /dev/cpu_dma_latency (docs/service.md, "The cold-core cost")
    device = tmp_path / "cpu_dma_latency"
    device.write_bytes(b"")
    process, url, _password = _start_up(tmp_path, cpu_latency_device=str(device))
    try:
        assert httpx.get(f"{url}/api/v1/health").json()["status"] == "ok"
        assert device.read_bytes() == struct.pack("i", 0)  # 0 us
        held = [fd for fd in Path(f"/proc/{process.pid}/fd").iterdir() if fd.resolve() == device]
        assert len(held) == 1
        # the worker and the supervisor log these once migrated: the Alembic check below
        # then covers their revision checks too, not only the API's
        started = (r" worker INFO \S+ polling ", r" supervisor INFO listening on ")
        deadline = time.monotonic() + 30
        while not all(re.search(p, (tmp_path / STDERR_FILE).read_text()) for p in started):
            assert time.monotonic() < deadline, (tmp_path / STDERR_FILE).read_text()
            time.sleep(0.05)
    finally:
        process.send_signal(signal.SIGTERM)
        assert process.wait(20) == 0
    # the API process's own INFO line shows, stamped as the service's; Alembic's revision
    # check of each child ("Context impl SQLiteImpl.") does not
    stderr = (tmp_path / STDERR_FILE).read_text()
    line = rf" service INFO holding a 0 us CPU latency request on {re.escape(str(device))}\n"
    assert re.search(line, stderr), stderr
    assert "Context impl" not in stderr and "non-transactional DDL" not in stderr, stderr


def test_user_add_reads_the_password_from_stdin(tmp_path: Path) -> None:
    done = _exo(
        "user",
        "add",
        "alice",
        "--role",
        "therapist",
        data_dir=tmp_path,
        stdin="alice-long-password\n",
    )
    assert done.returncode == 0 and "created therapist 'alice'" in done.stdout
    assert "alice-long-password" not in done.stdout + done.stderr
    again = _exo(
        "user",
        "add",
        "alice",
        "--role",
        "therapist",
        data_dir=tmp_path,
        stdin="alice-long-password\n",
    )
    assert again.returncode == 2 and "exists" in again.stderr
    short = _exo("user", "add", "bob", "--role", "admin", data_dir=tmp_path, stdin="short\n")
    assert short.returncode == 2 and "at least 12 characters" in short.stderr


def test_up_restarts_a_killed_worker_and_reports_it_in_health(tmp_path: Path) -> None:
    credentials = {"username": "t.up", "password": "therapist-up-secret"}
    added = _exo(
        "user", "add", "t.up", "--role", "therapist", data_dir=tmp_path,
        stdin=credentials["password"] + "\n",
    )  # fmt: skip
    assert added.returncode == 0, added.stderr
    process, url, _ = _start_up(tmp_path, lease_s="2")
    try:
        api = f"{url}/api/v1"
        assert httpx.get(f"{api}/health").json()["worker"]["alive"] is True
        token = httpx.post(f"{api}/auth/login", json=credentials).json()["access_token"]
        auth = {"Authorization": f"Bearer {token}"}
        patient = httpx.post(
            f"{api}/patients", headers=auth, json={"code": "UP-2", "height_m": 1.7,
                                                   "body_mass_kg": 65},
        ).json()  # fmt: skip
        body = {"patient_id": patient["id"], "type": "sit", "params": {"steps": 20, "step_s": 0.1}}
        job_id = httpx.post(f"{api}/motions", headers=auth, json=body).json()["job_id"]
        deadline = time.monotonic() + 20
        while httpx.get(f"{api}/jobs/{job_id}", headers=auth).json()["state"] != "running":
            assert time.monotonic() < deadline, "the worker of exo up did not claim the job"
            time.sleep(0.05)
        worker = _child(process.pid, "server.cli.worker")
        os.kill(worker, signal.SIGKILL)
        deadline = time.monotonic() + 10
        while (health := httpx.get(f"{api}/health").json())["worker"]["restarts"] < 1:
            assert time.monotonic() < deadline, f"exo up did not restart its worker: {health}"
            time.sleep(0.05)
        assert health["worker"]["last_exit_code"] == -signal.SIGKILL
        deadline = time.monotonic() + 30
        while (job := httpx.get(f"{api}/jobs/{job_id}", headers=auth).json())["state"] != (
            "succeeded"
        ):
            assert time.monotonic() < deadline, f"the killed worker's job was not rerun: {job}"
            time.sleep(0.1)
        assert job["attempts"] == 2
        health = httpx.get(f"{api}/health").json()
        assert health["status"] == "ok" and health["worker"]["alive"] is True
        restarted = _child(process.pid, "server.cli.worker")
        assert restarted != worker
    finally:
        process.send_signal(signal.SIGTERM)
        assert process.wait(20) == 0
