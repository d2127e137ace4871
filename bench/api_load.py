"""Bounded load test of the service: API latency p50/p99 and job throughput, 1 vs 2 workers.

Starts the API (uvicorn) and workers as separate processes on a fresh SQLite file in a
temporary folder, listening on 127.0.0.1 only, then drives them from this process.
Everything is bounded: a request count, a job count and a wall-clock deadline.

    python bench/api_load.py [--requests 2000] [--concurrency 8] [--jobs 40]
                             [--job-work-s 0.2] [--max-seconds 180] [--runner MODULE:FN]
                             [--think-clients 50] [--think-s 0.5] [--think-requests 1000]
                             [--no-cpu-latency-request]

Latency is measured twice: ``--concurrency`` clients without think time (the server
saturated: latency is then set by its throughput), and ``--think-clients`` clients each
waiting about ``--think-s`` between requests (a ward of consoles); each line prints issue
15's aim beside the figure, and the server's CPU time per request, the figure that least
depends on what else the machine runs, and the CPU wake-up latency in force (the kernel's
PM QoS, see docs/service.md). ``--think-requests 0`` skips the second phase, ``--jobs 0``
the throughput phase.

By default workers run :func:`run_motion` below, a CPU-bound stand-in for the solver
(``--job-work-s`` of busy work in 10 iterations, with progress reports), so throughput
measures the queue and the workers, not one motion's difficulty. ``--runner
solver.jobs:run_motion`` measures the real solver instead.
"""

from __future__ import annotations

import argparse
import ctypes
import hashlib
import os
import random
import secrets
import signal
import socket
import statistics
import struct
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from datetime import datetime
from pathlib import Path
from typing import Any

import httpx

from hardware.pacing import CPU_LATENCY_DEVICE
from server.accounts import create_user
from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.models import Role
from server.settings import Settings
from solver.jobs import JobCancelled, MotionResult

HERE = Path(__file__).resolve().parent
LOAD_BEFORE = ""
# Issue 15's aims, and the 8-client figures it measured on the code before it.
AIM_SATURATED_P99_MS = 30.0
AIM_THINKING_P99_MS = 60.0
BEFORE_8_CLIENTS = "p50    51   ms   p99   107   ms   (GET /health p50 36 ms)"


def check_params(
    _kind: str, _params: dict[str, Any], *, wearer: dict[str, float] | None = None
) -> None:
    """``POST /motions``'s parameter check for :func:`run_motion`: any params are fine."""


def run_motion(
    kind: str,
    params: dict[str, Any],
    *,
    wearer: dict[str, float] | None,
    on_progress: Callable[[dict[str, Any]], None],
    should_cancel: Callable[[], bool],
) -> MotionResult:
    """``params["work_s"]`` [s] of work in 10 iterations, busy on the CPU (like the solver)
    or, with ``params["work"] == "sleep"``, waiting; returns a tiny trajectory."""
    work_s = float(params.get("work_s", 0.2))
    for iteration in range(10):
        if should_cancel():
            raise JobCancelled("cancelled")
        if params.get("work") == "sleep":
            time.sleep(work_s / 10)
        else:
            end = time.process_time() + work_s / 10
            while time.process_time() < end:
                pass
        on_progress(
            {
                "iteration": iteration + 1,
                "cost": 1.0,
                "feasibility": 0.0,
                "fraction": (iteration + 1) / 10,
            }
        )
    data = f"bench {kind} {sorted(params.items())} {wearer}".encode()
    return MotionResult(
        data,
        hashlib.sha256(data).hexdigest(),
        {
            "converged": True,
            "iterations": 10,
            "solve_time_s": work_s,
            "cost": 1.0,
            "backend": "bench",
        },
        {"passed": True, "checks": {}},
        {"t": [0.0, 1.0]},
    )


def _die_with_parent() -> None:
    """In a child: SIGTERM when this benchmark dies, even by SIGKILL (Linux prctl)."""
    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # 1 = PR_SET_PDEATHSIG


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _percentile(samples: list[float], q: float) -> float:
    return (
        statistics.quantiles(samples, n=100, method="inclusive")[q - 1]
        if len(samples) > 1
        else samples[0]
    )


class Bench:
    """The processes under test and a logged-in therapist client."""

    def __init__(self, data_dir: Path, runner: str, cpu_latency_request: bool = True) -> None:
        self.env = {k: v for k, v in os.environ.items() if not k.startswith("EXO_")}
        self.env.pop("DATABASE_URL", None)
        self.env.update(
            {
                "EXO_DATA_DIR": str(data_dir),
                "EXO_JOB_RUNNER": runner,
                "EXO_WORKER_POLL_S": "0.05",
                # One loopback client plays many users: lift the per-client allowances.
                "EXO_LOGIN_BURST": "100000",
                "EXO_LOGIN_RATE_PER_S": "100000",
                "EXO_MAX_ACTIVE_JOBS_PER_USER": "100000",
                "PYTHONPATH": os.pathsep.join(
                    filter(None, [str(HERE), os.environ.get("PYTHONPATH")])
                ),
            }
        )
        if not cpu_latency_request:  # the API's default holds it (docs/service.md)
            self.env["EXO_CPU_LATENCY_DEVICE"] = ""
        if runner.startswith("api_load:"):  # its params are not the solver's
            self.env["EXO_PARAMS_CHECKER"] = "api_load:check_params"
        self.data_dir = data_dir
        self.password = secrets.token_urlsafe(16)
        db = Database(make_engine(Settings(data_dir=data_dir)))
        upgrade(db.engine)
        with db.transaction("durable") as session:
            create_user(session, "bench", self.password, Role.THERAPIST, actor=None)
        db.dispose()
        self.port = _free_port()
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
                str(self.port),
                "--log-level",
                "warning",
            ],
            env=self.env,
            preexec_fn=_die_with_parent,
        )
        self.workers: list[subprocess.Popen[bytes]] = []
        self.base = f"http://127.0.0.1:{self.port}/api/v1"
        self._wait_healthy()
        token = (
            httpx.post(
                f"{self.base}/auth/login", json={"username": "bench", "password": self.password}
            )
            .raise_for_status()
            .json()["access_token"]
        )
        self.headers = {"Authorization": f"Bearer {token}"}
        self.patient = (
            httpx.post(
                f"{self.base}/patients",
                headers=self.headers,
                json={"code": "BENCH-1", "height_m": 1.75, "body_mass_kg": 75},
            )
            .raise_for_status()
            .json()["id"]
        )

    def _wait_healthy(self) -> None:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{self.base}/health", timeout=1).status_code == 200:
                    return
            except httpx.TransportError:
                time.sleep(0.1)
        raise RuntimeError("the API did not come up within 30 s")

    def start_workers(self, n: int) -> None:
        for i in range(n):
            self.workers.append(
                subprocess.Popen(
                    [sys.executable, "-m", "server.cli.worker", "--worker-id", f"bench-{i}"],
                    env=self.env,
                    preexec_fn=_die_with_parent,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                )
            )

    def stop_workers(self) -> None:
        for worker in self.workers:
            worker.terminate()
        for worker in self.workers:
            worker.wait(30)
        self.workers.clear()

    def close(self) -> None:
        self.stop_workers()
        self.server.terminate()
        self.server.wait(30)


def _server_cpu_s(pid: int) -> float:
    """CPU time [s] (user + system) the process ``pid`` has used so far."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _cpu_latency_in_force() -> str:
    """The kernel's CPU wake-up latency limit now (the strictest PM QoS request in force:
    0 us while the API holds its request), or why it cannot be read."""
    try:
        with open(CPU_LATENCY_DEVICE, "rb") as device:
            return f"{struct.unpack('i', device.read(4))[0]} us"
    except OSError as error:
        return f"unknown ({CPU_LATENCY_DEVICE}: {error.strerror})"


def measure_latency(
    bench: Bench, requests: int, concurrency: int, deadline: float, think_s: float = 0.0
) -> dict:
    """Latency [ms] of a read/write mix: ``concurrency`` clients, each its own connection
    (made before the clock starts), each sending its share of ``requests`` one after the
    other and waiting a think time drawn uniformly from [0.5, 1.5] x ``think_s`` [s] after
    each answer (0: none, so the clients keep the server saturated). Also the server's CPU
    time per request [ms]."""
    job_id = httpx.post(
        f"{bench.base}/motions",
        headers=bench.headers,
        json={"patient_id": bench.patient, "type": "sit"},
    ).json()["job_id"]
    mix = [
        ("GET /jobs/{id}", "GET", f"/jobs/{job_id}", None),
        ("GET /patients", "GET", "/patients", None),
        ("GET /patients/{id}", "GET", f"/patients/{bench.patient}", None),
        ("GET /health", "GET", "/health", None),
        ("POST /motions", "POST", "/motions", {"patient_id": bench.patient, "type": "walk"}),
    ]

    # Each client is made and connected before the clock starts, like a console that keeps
    # its connection: making 50 httpx clients (an SSL context each) while others are timed
    # put a few hundred ms of this process's CPU into the first requests.
    clients = [
        httpx.Client(base_url=bench.base, headers=bench.headers, timeout=30)
        for _ in range(concurrency)
    ]
    for client in clients:
        client.get("/health").raise_for_status()

    def client_loop(index: int) -> list[tuple[str, float, int]]:
        rng = random.Random(index)
        client, done = clients[index], []
        if think_s > 0:  # staggered starts: the clients do not all arrive at once
            time.sleep(rng.uniform(0.0, think_s))
        for i in range(index, requests, concurrency):
            if time.monotonic() > deadline:
                break
            name, method, path, body = mix[i % len(mix)]
            start = time.perf_counter()
            status = client.request(method, path, json=body).status_code
            done.append((name, (time.perf_counter() - start) * 1e3, status))
            if think_s > 0:
                time.sleep(rng.uniform(0.5, 1.5) * think_s)
        return done

    cpu_latency = _cpu_latency_in_force()
    cpu_before = _server_cpu_s(bench.server.pid)
    with ThreadPoolExecutor(concurrency) as pool:
        results = list(pool.map(client_loop, range(concurrency)))
    cpu_s = _server_cpu_s(bench.server.pid) - cpu_before
    for client in clients:
        client.close()
    samples: dict[str, list[float]] = {name: [] for name, *_ in mix}
    errors = 0
    for name, ms, status in (row for rows in results for row in rows):
        samples[name].append(ms)
        errors += status >= 400
    _cancel_queued(bench)
    every = [ms for values in samples.values() for ms in values]
    return {
        "all": every,
        "by_endpoint": samples,
        "errors": errors,
        "server_cpu_ms": 1e3 * cpu_s / max(len(every), 1),
        "cpu_latency": cpu_latency,
    }


def _cancel_queued(bench: Bench) -> None:
    """Cancel the jobs the latency phase queued, so the throughput phase starts empty."""
    with httpx.Client(base_url=bench.base, headers=bench.headers, timeout=30) as client:
        while queued := client.get("/jobs", params={"state": "queued", "limit": 500}).json():
            for job in queued:
                client.post(f"/jobs/{job['id']}/cancel").raise_for_status()


def measure_throughput(
    bench: Bench, workers: int, jobs: int, params: dict[str, Any], deadline: float
) -> tuple[float, float]:
    """(jobs per second, seconds) for ``jobs`` (at least 1) queued jobs on ``workers`` worker
    processes.

    The queue is filled first; the span runs from the first claim to the last finish, by
    the jobs' own timestamps, so neither worker start-up nor submission is counted.
    """
    if jobs < 1:
        raise ValueError(f"a throughput needs at least one job, got {jobs}")
    with httpx.Client(base_url=bench.base, headers=bench.headers, timeout=30) as client:
        ids = {
            client.post(
                "/motions",
                json={"patient_id": bench.patient, "type": "stand", "params": params},
            ).json()["job_id"]
            for _ in range(jobs)
        }
        bench.start_workers(workers)
        done: list[dict[str, Any]] = []
        while len(done) < jobs and time.monotonic() < deadline:
            time.sleep(0.2)
            listed = client.get("/jobs", params={"state": "succeeded", "limit": jobs}).json()
            done = [job for job in listed if job["id"] in ids]
    bench.stop_workers()
    if len(done) < jobs:
        raise RuntimeError(f"{jobs - len(done)} jobs unfinished at the deadline")
    first = min(datetime.fromisoformat(job["started_at"]) for job in done)
    last = max(datetime.fromisoformat(job["finished_at"]) for job in done)
    span_s = (last - first).total_seconds()
    return jobs / span_s, span_s


def _print_latency(latency: dict, clients: int, think_s: float, aim_ms: float) -> None:
    every = latency["all"]
    pace = f"{think_s:g} s think time" if think_s > 0 else "no think time"
    print(
        f"API latency over {len(every)} requests, {clients} concurrent clients, {pace}, "
        f"{latency['errors']} errors (SQLite, loopback):"
    )
    print(
        f"  load average before: {LOAD_BEFORE}, cores: {os.cpu_count()}, "
        f"CPU wake-up latency limit: {latency['cpu_latency']}"
    )
    p99 = _percentile(every, 99)
    verdict = "met" if p99 <= aim_ms else "NOT met"
    print(
        f"  all                p50 {_percentile(every, 50):7.1f} ms   p99 {p99:7.1f} ms   "
        f"(aim p99 <= {aim_ms:g} ms: {verdict})"
    )
    if think_s == 0 and clients == 8:
        print(f"  before issue 15    {BEFORE_8_CLIENTS}")
    for name, values in latency["by_endpoint"].items():
        print(
            f"  {name:<18} p50 {_percentile(values, 50):7.1f} ms   "
            f"p99 {_percentile(values, 99):7.1f} ms"
        )
    print(f"  server CPU per request {latency['server_cpu_ms']:.2f} ms")


def main() -> int:
    """Run the bounded benchmark and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--requests", type=int, default=2000)
    parser.add_argument("--concurrency", type=int, default=8)
    parser.add_argument("--jobs", type=int, default=40, help="0 skips the throughput phase")
    parser.add_argument("--job-work-s", type=float, default=0.2)
    parser.add_argument("--max-seconds", type=float, default=180.0)
    parser.add_argument("--runner", default="api_load:run_motion")
    parser.add_argument("--think-clients", type=int, default=50)
    parser.add_argument("--think-s", type=float, default=0.5)
    parser.add_argument("--think-requests", type=int, default=1000, help="0 skips that phase")
    parser.add_argument(
        "--no-cpu-latency-request",
        action="store_true",
        help="the API without its 0 us CPU latency request (EXO_CPU_LATENCY_DEVICE empty)",
    )
    args = parser.parse_args()
    deadline = time.monotonic() + args.max_seconds
    global LOAD_BEFORE
    LOAD_BEFORE = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    with tempfile.TemporaryDirectory(prefix="exo-bench-") as tmp:
        bench = Bench(Path(tmp), args.runner, not args.no_cpu_latency_request)
        try:
            scenarios = (
                (args.concurrency, 0.0, args.requests, AIM_SATURATED_P99_MS),
                (args.think_clients, args.think_s, args.think_requests, AIM_THINKING_P99_MS),
            )
            for clients, think_s, requests, aim_ms in scenarios:
                if requests <= 0:
                    continue
                latency = measure_latency(bench, requests, clients, deadline, think_s)
                _print_latency(latency, clients, think_s, aim_ms)
            for work in ("cpu", "sleep") if args.jobs > 0 else ():
                params = {"work_s": args.job_work_s, "work": work}
                print(
                    f"Job throughput, {args.jobs} jobs of {args.job_work_s} s {work} work each "
                    f"({args.runner}):"
                )
                for workers in (1, 2):
                    rate, seconds = measure_throughput(bench, workers, args.jobs, params, deadline)
                    ideal = workers / args.job_work_s
                    print(
                        f"  {workers} worker{'s' if workers > 1 else ' '}  {rate:6.2f} jobs/s   "
                        f"({seconds:.1f} s; {100 * rate / ideal:.0f} % of {ideal:.0f} jobs/s)"
                    )
        finally:
            bench.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
