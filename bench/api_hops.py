"""In-process cost of the API's requests: thread-pool hops and CPU time per request.

Calls the ASGI app directly (no socket, no uvicorn, no HTTP client) on a fresh SQLite file
in a temporary folder, with ``anyio.to_thread.run_sync`` wrapped to count the thread-pool
hops each request makes. These figures move much less with the machine's other load than
``bench/api_load.py``'s latencies:

    python bench/api_hops.py [--rounds 7] [--requests 200] [--concurrency 8]

For each request of ``api_load.py``'s mix it prints the hops per request, the process CPU
time per request (the minimum over ``--rounds`` rounds of ``--requests`` requests one after
the other; the app's event loop and its pool threads, and this driver's few microseconds)
and then the latency p50/p99 with ``--concurrency`` tasks sending the mix without pause on
the app's own event loop (the event loop saturated, as in ``api_load.py``'s first phase,
but without sockets).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import statistics
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import anyio.to_thread

from server.accounts import create_user
from server.api import one_hop
from server.api.app import create_app
from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.models import Role
from server.settings import Settings

HERE = Path(__file__).resolve().parent
PASSWORD = "bench-password-correct-horse"


class HopCounter:
    """Counts calls of ``anyio.to_thread.run_sync`` (FastAPI's and Starlette's
    ``run_in_threadpool`` call it) and of ``server.api.one_hop.run_in_thread`` (the direct
    hop of the ``@in_one_hop`` routes): every thread-pool hop of the app, while installed;
    and times each hop's parts [s]: waiting for a thread, running in it (wall and the
    thread's CPU) and waiting for the event loop to resume the request afterwards."""

    def __init__(self) -> None:
        self.hops = 0
        self.parts: list[tuple[float, float, float, float]] = []
        self._originals: tuple[Callable[..., Any], Callable[..., Any]] | None = None

    def _counting(self, original: Callable[..., Any]) -> Callable[..., Any]:
        async def counted(func: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
            self.hops += 1
            times: list[float] = [time.perf_counter()]

            def timed(*inner: Any) -> Any:
                times.append(time.perf_counter())
                cpu = time.thread_time()
                try:
                    return func(*inner)
                finally:
                    times.append(time.thread_time() - cpu)
                    times.append(time.perf_counter())

            try:
                return await original(timed, *args, **kwargs)
            finally:
                if len(times) == 4:
                    submitted, started, cpu_s, ended = times
                    resumed = time.perf_counter()
                    self.parts.append(
                        (started - submitted, ended - started, cpu_s, resumed - ended)
                    )

        return counted

    def __enter__(self) -> HopCounter:
        self._originals = (anyio.to_thread.run_sync, one_hop.run_in_thread)
        anyio.to_thread.run_sync = self._counting(self._originals[0])
        one_hop.run_in_thread = self._counting(self._originals[1])
        return self

    def __exit__(self, *exc: object) -> None:
        anyio.to_thread.run_sync, one_hop.run_in_thread = self._originals


class AsgiClient:
    """Sends one HTTP request at a time straight into an ASGI app."""

    def __init__(self, app: Any, token: str = "") -> None:
        self.app, self.token = app, token

    async def request(self, method: str, path: str, body: Any = None) -> tuple[int, Any]:
        """(status, decoded JSON body or None) of ``method path`` with a JSON ``body``."""
        raw = b"" if body is None else json.dumps(body).encode()
        headers = [(b"host", b"127.0.0.1:8000"), (b"content-type", b"application/json")]
        headers.append((b"content-length", str(len(raw)).encode()))
        if self.token:
            headers.append((b"authorization", f"Bearer {self.token}".encode()))
        path, _, query = path.partition("?")
        scope = {
            "type": "http",
            "asgi": {"version": "3.0"},
            "http_version": "1.1",
            "method": method,
            "scheme": "http",
            "path": path,
            "raw_path": path.encode(),
            "query_string": query.encode(),
            "root_path": "",
            "headers": headers,
            "client": ("127.0.0.1", 50000),
            "server": ("127.0.0.1", 8000),
        }
        sent = False
        status, chunks = 0, []

        async def receive() -> dict[str, Any]:
            nonlocal sent
            if sent:
                await asyncio.Event().wait()  # nothing more: the client waits (disconnect)
            sent = True
            return {"type": "http.request", "body": raw, "more_body": False}

        async def send(message: dict[str, Any]) -> None:
            nonlocal status
            if message["type"] == "http.response.start":
                status = message["status"]
            elif message["type"] == "http.response.body":
                chunks.append(message.get("body", b""))

        await asyncio.sleep(0)  # a request arrives through the loop's selector, not inline
        await self.app(scope, receive, send)
        data = b"".join(chunks)
        return status, json.loads(data) if data else None


def _percentile(samples: list[float], q: int) -> float:
    return statistics.quantiles(samples, n=100, method="inclusive")[q - 1]


def _make_app(data_dir: Path) -> Any:
    settings = Settings(
        data_dir=data_dir,
        params_checker="api_load:check_params",
        max_active_jobs_per_user=1_000_000,
    )
    db = Database(make_engine(settings))
    upgrade(db.engine)
    with db.transaction("durable") as session:
        create_user(session, "bench", PASSWORD, Role.THERAPIST, actor=None)
    db.dispose()
    return create_app(settings)


async def _measure(app: Any, rounds: int, requests: int, concurrency: int) -> None:
    anon = AsgiClient(app)
    status, login = await anon.request(
        "POST", "/api/v1/auth/login", {"username": "bench", "password": PASSWORD}
    )
    assert status == 200, login
    client = AsgiClient(app, login["access_token"])
    status, patient = await client.request(
        "POST", "/api/v1/patients", {"code": "BENCH-1", "height_m": 1.75, "body_mass_kg": 75}
    )
    assert status == 201, patient
    status, motion = await client.request(
        "POST", "/api/v1/motions", {"patient_id": patient["id"], "type": "sit"}
    )
    assert status == 201, motion
    mix = [
        ("GET /jobs/{id}", "GET", f"/api/v1/jobs/{motion['job_id']}", None),
        ("GET /patients", "GET", "/api/v1/patients", None),
        ("GET /patients/{id}", "GET", f"/api/v1/patients/{patient['id']}", None),
        ("GET /health", "GET", "/api/v1/health", None),
        ("POST /motions", "POST", "/api/v1/motions", {"patient_id": patient["id"], "type": "walk"}),
        ("POST /jobs/{id}/cancel", "POST", None, None),
    ]
    print(f"In process, one request at a time (min of {rounds} x {requests} requests):")
    print(f"  load average before: {', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    for name, method, path, body in mix:
        cpu_ms, hops = [], Counter()
        for _ in range(rounds):
            targets = [path] * requests
            if path is None:  # a fresh queued job for each cancel, made outside the clock
                targets = []
                for _ in range(requests):
                    _, made = await client.request("POST", "/api/v1/motions", mix[4][3])
                    targets.append(f"/api/v1/jobs/{made['job_id']}/cancel")
            with HopCounter() as counter:
                start = time.process_time()
                for target in targets:
                    status, answer = await client.request(method, target, body)
                    assert status < 400, (name, status, answer)
                cpu_ms.append(1e3 * (time.process_time() - start) / requests)
            hops[counter.hops / requests] += 1
        print(
            f"  {name:<22} hops per request {', '.join(f'{h:g}' for h in sorted(hops))}   "
            f"CPU per request {min(cpu_ms):5.2f} ms (median {statistics.median(cpu_ms):5.2f})"
        )
    await _saturated(client, mix[:5], requests * len(mix[:5]), concurrency)


async def _saturated(
    client: AsgiClient, mix: list[tuple[str, str, str, Any]], requests: int, concurrency: int
) -> None:
    samples: dict[str, list[float]] = {name: [] for name, *_ in mix}

    async def one_client(index: int) -> None:
        for i in range(index, requests, concurrency):
            name, method, path, body = mix[i % len(mix)]
            start = time.perf_counter()
            status, answer = await client.request(method, path, body)
            assert status < 400, (name, status, answer)
            samples[name].append(1e3 * (time.perf_counter() - start))

    with HopCounter() as counter:
        cpu_start, wall_start = time.process_time(), time.perf_counter()
        await asyncio.gather(*(one_client(i) for i in range(concurrency)))
        cpu_s, wall_s = time.process_time() - cpu_start, time.perf_counter() - wall_start
    every = [ms for values in samples.values() for ms in values]
    if counter.parts:
        medians = [1e3 * statistics.median(part) for part in zip(*counter.parts, strict=True)]
        print(
            "Thread-pool hops under that load, median [ms]: wait for a thread "
            f"{medians[0]:.2f}, in the thread {medians[1]:.2f} (its CPU {medians[2]:.2f}), "
            f"wait for the event loop after {medians[3]:.2f}"
        )
    print(
        f"In process, {concurrency} tasks without pause, {requests} requests "
        f"({requests / wall_s:.0f} requests/s, CPU {1e3 * cpu_s / requests:.2f} ms and "
        f"{counter.hops / requests:.2f} hops per request):"
    )
    print(f"  load average before: {', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    print(
        f"  all                    p50 {_percentile(every, 50):6.1f} ms   p99 "
        f"{_percentile(every, 99):6.1f} ms"
    )
    for name, values in samples.items():
        print(
            f"  {name:<22} p50 {_percentile(values, 50):6.1f} ms   p99 "
            f"{_percentile(values, 99):6.1f} ms"
        )


def main() -> int:
    """Measure and print."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--requests", type=int, default=200)
    parser.add_argument("--concurrency", type=int, default=8)
    parser.add_argument(
        "--switch-interval-s", type=float, default=None, help="sys.setswitchinterval first"
    )
    args = parser.parse_args()
    if args.switch_interval_s is not None:
        sys.setswitchinterval(args.switch_interval_s)
    sys.path.insert(0, str(HERE))  # api_load's parameter check, as in api_load.py's server
    with tempfile.TemporaryDirectory(prefix="exo-hops-") as tmp:
        app = _make_app(Path(tmp))
        asyncio.run(_measure(app, args.rounds, args.requests, args.concurrency))
        app.state.database.dispose()
    return 0


if __name__ == "__main__":
    sys.exit(main())
