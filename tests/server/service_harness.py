"""Real processes for the service tests: an API server (uvicorn) and worker processes."""

from __future__ import annotations

import ctypes
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import httpx
import psycopg
import pytest

from server.accounts import create_user
from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.models import Role
from server.settings import Settings

HERE = Path(__file__).resolve().parent
PG_DSN = "host=127.0.0.1 port=5432 user=postgres dbname=postgres connect_timeout=3"
TEST_RUNNER = "service_runner:run_motion"
TEST_PARAMS_CHECKER = "service_runner:check_params"
USERS = {
    "admin": Role.ADMIN,
    "engineer": Role.ENGINEER,
    "ther_a": Role.THERAPIST,
    "ther_b": Role.THERAPIST,
}


PR_SET_PDEATHSIG = 1


# uvicorn imports the app (FastAPI, SQLAlchemy, the solver's parameter definitions) in a few
# seconds on a quiet machine; a loaded 2-core one took over 20 s.
SERVER_START_TIMEOUT_S = 60


def die_with_parent() -> None:
    """In a child: get SIGTERM when the test process dies, even by SIGKILL (Linux), so a
    killed test run leaves no server or worker behind on a shared machine."""
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def password_of(username: str) -> str:
    """The test password of ``username`` (long enough for the policy)."""
    return f"pw-{username}-correct-horse"


def free_port() -> int:
    """A TCP port free on the loopback interface right now."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def postgres_reason() -> str | None:
    """Why PostgreSQL tests cannot run, or None when 127.0.0.1:5432 answers."""
    try:
        with psycopg.connect(PG_DSN):
            return None
    except psycopg.OperationalError as error:
        return f"PostgreSQL on 127.0.0.1:5432 unreachable: {error}".strip()


def require_postgres() -> None:
    """Skip the calling test when PostgreSQL is unreachable, or fail it if the environment
    says it must be there (``EXO_REQUIRE_POSTGRES=1``, set by CI)."""
    reason = postgres_reason()
    if reason is None:
        return
    if os.environ.get("EXO_REQUIRE_POSTGRES") == "1":
        pytest.fail(f"EXO_REQUIRE_POSTGRES=1 but {reason}")
    pytest.skip(reason)


@contextmanager
def postgres_database() -> Iterator[str]:
    """A fresh, empty PostgreSQL database; yields its SQLAlchemy URL, drops it after."""
    name = f"exo_test_{uuid.uuid4().hex[:10]}"
    with psycopg.connect(PG_DSN, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    try:
        yield f"postgresql+psycopg://postgres@127.0.0.1:5432/{name}"
    finally:
        with psycopg.connect(PG_DSN, autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')


def allow_connections(database_url: str, allowed: bool) -> None:
    """Let the PostgreSQL database of ``database_url`` (a SQLAlchemy URL or a DSN ending in
    its name) take connections again, or refuse every new one and end the open ones (a
    server's pool included): a database out of reach, as a crash or a network cut leaves it."""
    name = database_url.rsplit("/", 1)[1]
    with psycopg.connect(PG_DSN, autocommit=True) as conn:
        conn.execute(f'ALTER DATABASE "{name}" WITH ALLOW_CONNECTIONS {str(allowed).lower()}')
        if not allowed:
            conn.execute(
                "SELECT pg_terminate_backend(pid) FROM pg_stat_activity "
                "WHERE datname = %s AND pid <> pg_backend_pid()",
                (name,),
            )


@dataclass
class Service:
    """One data directory / database with its settings, server and workers."""

    data_dir: Path
    env: dict[str, str]
    url: str = ""
    server: subprocess.Popen[bytes] | None = None
    workers: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)
    supervisor: subprocess.Popen[bytes] | None = None

    @property
    def settings(self) -> Settings:
        """The same settings the processes read from ``env``."""
        overrides = {k[4:].lower(): v for k, v in self.env.items() if k.startswith("EXO_")}
        overrides.pop("test_ledger", None)
        return Settings(**overrides)

    @property
    def ledger(self) -> Path:
        """The test runner's execution ledger."""
        return Path(self.env["EXO_TEST_LEDGER"])

    def database(self) -> Database:
        """A database handle for direct inspection (dispose it after use)."""
        return Database(make_engine(self.settings))

    def start_server(self) -> None:
        """Start uvicorn on a free loopback port and wait until /health answers."""
        port = free_port()
        self.url = f"http://127.0.0.1:{port}"
        log = open(self.data_dir / "server.log", "ab")  # noqa: SIM115 (kept by the process)
        self.server = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "uvicorn",
                "--factory",
                "server.api.app:app_from_environment",
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--log-level",
                "warning",
            ],
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
            preexec_fn=die_with_parent,
        )
        deadline = time.monotonic() + SERVER_START_TIMEOUT_S
        while time.monotonic() < deadline:
            if self.server.poll() is not None:
                raise RuntimeError(f"server exited: {(self.data_dir / 'server.log').read_text()}")
            try:
                if httpx.get(f"{self.url}/api/v1/health", timeout=1).status_code == 200:
                    return
            except httpx.TransportError:
                time.sleep(0.1)
        raise RuntimeError(f"server did not answer /health within {SERVER_START_TIMEOUT_S} s")

    def start_worker(self, worker_id: str) -> subprocess.Popen[bytes]:
        """Start ``exo worker`` as its own process."""
        log = open(self.data_dir / f"{worker_id}.log", "ab")  # noqa: SIM115
        process = subprocess.Popen(
            [sys.executable, "-m", "server.cli.worker", "--worker-id", worker_id],
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
            preexec_fn=die_with_parent,
        )
        self.workers[worker_id] = process
        return process

    def stop_worker(self, worker_id: str, sig: int = signal.SIGTERM) -> int:
        """Signal a worker and wait for its exit code."""
        process = self.workers.pop(worker_id)
        process.send_signal(sig)
        return process.wait(20)

    def stop_workers(self) -> None:
        """Kill every worker still running."""
        for worker_id in list(self.workers):
            if self.workers[worker_id].poll() is None:
                self.stop_worker(worker_id, signal.SIGKILL)
            else:
                self.workers.pop(worker_id)

    def start_supervisor(
        self,
        timeout_s: float = 60.0,
        can_keys: dict[str, int] | None = None,
        **supervisor: float,
    ) -> subprocess.Popen[bytes]:
        """Start ``exo supervisor`` (the simulated robot) and wait until its channel answers;
        ``supervisor`` overrides keys of its ``[supervisor]`` settings and ``can_keys`` of
        its ``[can]`` table (a config file)."""
        from server.supervisor.channel import ChannelClient, SupervisorUnavailable, socket_path

        log = open(self.data_dir / "supervisor.log", "ab")  # noqa: SIM115
        command = [sys.executable, "-m", "server.cli.supervisor"]
        if supervisor or can_keys:
            config = self.data_dir / "robot.toml"
            config.write_text(robot_config(supervisor, can_keys), encoding="utf-8")
            command += ["--config", str(config)]
        self.supervisor = subprocess.Popen(
            command,
            env=self.env,
            stdout=log,
            stderr=subprocess.STDOUT,
            preexec_fn=die_with_parent,
        )
        client = ChannelClient(socket_path(self.data_dir), timeout_s=1.0)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.supervisor.poll() is not None:
                raise RuntimeError(f"supervisor exited with {self.supervisor.returncode}")
            try:
                if client.call("status")["state"] == "inactive":
                    return self.supervisor
            except SupervisorUnavailable:
                pass
            time.sleep(0.1)
        raise RuntimeError(f"supervisor not inactive within {timeout_s} s")

    def stop_supervisor(self, sig: int = signal.SIGTERM) -> int:
        """Signal the supervisor and wait for its exit code."""
        process, self.supervisor = self.supervisor, None
        if process is None:
            return 0
        process.send_signal(sig)
        return process.wait(30)

    def stop(self) -> None:
        """Stop every process started here."""
        self.stop_workers()
        if self.supervisor is not None and self.supervisor.poll() is None:
            self.stop_supervisor(signal.SIGKILL)
        if self.server is not None and self.server.poll() is None:
            self.server.terminate()
            self.server.wait(20)

    def login(self, username: str) -> httpx.Client:
        """An HTTP client carrying ``username``'s bearer token."""
        answer = httpx.post(
            f"{self.url}/api/v1/auth/login",
            json={"username": username, "password": password_of(username)},
            timeout=30,  # Argon2 is slow on purpose; a loaded 2-core machine took over 5 s
        )
        answer.raise_for_status()
        token = answer.json()["access_token"]
        return httpx.Client(
            base_url=f"{self.url}/api/v1",
            headers={"Authorization": f"Bearer {token}"},
            timeout=10,
        )


class Heartbeat:
    """The console's liveness token, renewed every 0.25 s from a thread while running."""

    def __init__(self, client: httpx.Client, session_id: int) -> None:
        self.client, self.session_id = client, session_id
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(0.25):
            self.client.post(f"/sessions/{self.session_id}/heartbeat")

    def __enter__(self) -> Heartbeat:
        self.client.post(f"/sessions/{self.session_id}/heartbeat").raise_for_status()
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(2)


def robot_config(supervisor: dict[str, float], can_keys: dict[str, int] | None = None) -> str:
    """A configuration file: the embedded default layout and rate plus ``can_keys``, and
    ``supervisor`` settings."""
    from hardware.supervisor.settings import RobotConfiguration

    can = RobotConfiguration.default().can
    lines = ["[can]", f"rate_hz = {can.rate_hz}"]
    lines += [f"{key} = {value}" for key, value in (can_keys or {}).items()]
    for bus in can.buses:
        drives = ", ".join(f'"{d}"' for d in bus.drives)
        lines += [
            "[[can.bus]]",
            f'name = "{bus.name}"',
            f'channel = "{bus.channel}"',
            f'protocol = "{bus.protocol}"',
            f"nominal_bitrate = {bus.nominal_bitrate}",
            f"data_bitrate = {bus.data_bitrate}",
            f"drives = [{drives}]",
        ]
    lines.append("[supervisor]")
    lines += [f"{key} = {value}" for key, value in supervisor.items()]
    return "\n".join(lines) + "\n"


def prepare_service(data_dir: Path, database_url: str | None = None, **settings: str) -> Service:
    """Migrate a fresh database and create the test users; start nothing yet."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("EXO_")}
    env.pop("DATABASE_URL", None)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(HERE), env.get("PYTHONPATH")]))
    env["EXO_DATA_DIR"] = str(data_dir)
    env["EXO_JOB_RUNNER"] = TEST_RUNNER
    env["EXO_PARAMS_CHECKER"] = TEST_PARAMS_CHECKER
    env["EXO_TEST_LEDGER"] = str(data_dir / "ledger.txt")
    defaults = {
        "lease_s": "2",
        "worker_poll_s": "0.05",
        "sse_poll_s": "0.05",
        "progress_interval_s": "0.05",
        # Every test client logs in from 127.0.0.1: lift the per-address and per-user
        # allowances (test_service_throttle.py checks them with their defaults' shape).
        "login_burst": "100000",
        "login_rate_per_s": "100000",
        "max_active_jobs_per_user": "100000",
    }
    for key, value in {**defaults, **settings}.items():
        env[f"EXO_{key.upper()}"] = str(value)
    if database_url:
        env["EXO_DATABASE_URL"] = database_url
    service = Service(data_dir=data_dir, env=env)
    db = service.database()
    upgrade(db.engine)
    with db.transaction("durable") as session:
        for username, role in USERS.items():
            create_user(session, username, password_of(username), role, actor=None)
    db.dispose()
    return service


def assert_wal_checkpoints(database: Path, what: str) -> None:
    """A passive checkpoint of the SQLite file ``database`` copies every WAL frame back:
    no open read transaction pins an old snapshot (``what`` names the suspect)."""
    con = sqlite3.connect(database)
    try:
        for _ in range(50):  # a poll's own short read may overlap one attempt
            busy, frames, done = con.execute("PRAGMA wal_checkpoint(PASSIVE)").fetchone()
            if busy == 0 and frames == done:
                break
            time.sleep(0.02)
        assert (busy, frames) == (0, done), f"{what} pins an old WAL snapshot"
    finally:
        con.close()
