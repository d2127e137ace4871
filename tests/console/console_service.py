"""A real ``exo up`` (API, worker and 3D preview process) on a temporary data folder."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import httpx

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT / "tests" / "server"))

from service_harness import (  # noqa: E402
    Service,
    die_with_parent,
    password_of,
    prepare_service,
)

# The test browser logs in from 127.0.0.1 many times: lift the per-address allowances.
TEST_SETTINGS = {
    "login_burst": "100000",
    "login_rate_per_s": "100000",
    "max_active_jobs_per_user": "100000",
    "sse_poll_s": "0.05",
    "progress_interval_s": "0.05",
    "worker_poll_s": "0.1",
}
REAL_SOLVER = {"job_runner": "solver.jobs:run_motion", "params_checker": "solver.jobs:check_params"}


@dataclass
class RunningService:
    """``exo up`` as a process: its URL, data folder and printed first login."""

    process: subprocess.Popen[bytes]
    data_dir: Path
    url: str
    one_time_password: str | None

    @property
    def console(self) -> str:
        return f"{self.url}/console/"

    def output(self) -> str:
        return (self.data_dir / "exo-up.log").read_text()

    def preview_pid(self, timeout_s: float = 60) -> int:
        """Pid of the preview process, once it published its address."""
        path = self.data_dir / "preview" / "address.json"
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if path.exists():
                return int(__import__("json").loads(path.read_text())["pid"])
            time.sleep(0.2)
        raise AssertionError(f"the preview process did not start:\n{self.output()}")

    def api(self, username: str, password: str | None = None) -> httpx.Client:
        """An HTTP client with ``username``'s bearer token."""
        answer = httpx.post(
            f"{self.url}/api/v1/auth/login",
            json={"username": username, "password": password or password_of(username)},
        )
        answer.raise_for_status()
        token = answer.json()["access_token"]
        return httpx.Client(
            base_url=f"{self.url}/api/v1", headers={"Authorization": f"Bearer {token}"}, timeout=30
        )

    def stop(self) -> None:
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(30)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


def start_exo_up(data_dir: Path, env: dict[str, str]) -> RunningService:
    """Run ``exo up --port 0`` and wait for its welcome lines."""
    log_path = data_dir / "exo-up.log"
    log = open(log_path, "ab")  # noqa: SIM115 (kept by the process)
    process = subprocess.Popen(
        [sys.executable, "-m", "server.cli", "up", "--port", "0", "--data-dir", str(data_dir)],
        env=env,
        stdout=log,
        stderr=subprocess.STDOUT,
        preexec_fn=die_with_parent,
        cwd=ROOT,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        text = log_path.read_text()
        if "Stop with Ctrl-C." in text:
            url = re.search(r"service at (http://\S+)", text).group(1)
            otp = re.search(r"one-time password: (\S+)", text)
            return RunningService(process, data_dir, url, otp.group(1) if otp else None)
        if process.poll() is not None:
            raise RuntimeError(f"exo up exited:\n{text}")
        time.sleep(0.1)
    process.kill()
    raise RuntimeError(f"exo up did not start within 60 s:\n{log_path.read_text()}")


def fresh_env(data_dir: Path) -> dict[str, str]:
    """The environment of a brand-new installation (real solver), with test allowances."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("EXO_")}
    env.pop("DATABASE_URL", None)
    env["EXO_DATA_DIR"] = str(data_dir)
    for key, value in TEST_SETTINGS.items():
        env[f"EXO_{key.upper()}"] = value
    return env


def prepared_env(data_dir: Path) -> dict[str, str]:
    """A migrated database with the test accounts (admin, engineer, ther_a, ther_b)."""
    service = prepare_service(data_dir, **TEST_SETTINGS, **REAL_SOLVER)
    env = dict(service.env)
    env.pop("EXO_TEST_LEDGER", None)
    return env


@contextmanager
def robot_service(
    data_dir: Path,
    worker_id: str,
    supervisor: dict[str, float],
    can_keys: dict[str, int],
    database_url: str | None = None,
) -> Iterator[Service]:
    """API, one worker with the real solver, and the supervisor on the simulated robot
    (``supervisor`` and ``can_keys`` override its settings), on SQLite or ``database_url``."""
    service = prepare_service(data_dir, database_url, **TEST_SETTINGS, **REAL_SOLVER, lease_s="30")
    try:
        service.start_server()
        service.start_worker(worker_id)
        service.start_supervisor(can_keys=can_keys, **supervisor)
        yield service
    finally:
        service.stop()
