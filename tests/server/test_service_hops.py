"""Write routes cost one thread-pool hop and never write on the event loop.

The app runs in this process (its ASGI interface called through httpx, on an event loop of
its own) with ``anyio.to_thread.run_sync`` (FastAPI's and Starlette's ``run_in_threadpool``
go through it) and ``server.api.one_hop.run_in_thread`` wrapped to count every thread-pool
hop, and an engine listener recording the thread of every transaction's BEGIN. See
docs/service.md, "Durability and concurrency".
"""

from __future__ import annotations

import asyncio
import contextvars
import importlib
import inspect
import pkgutil
import sqlite3
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from datetime import timedelta
from pathlib import Path
from typing import Any

import anyio.to_thread
import httpx
import pytest
import service_runner
from fastapi.routing import APIRoute
from fresh_loop import run_in_fresh_loop
from service_harness import TEST_PARAMS_CHECKER, password_of
from sqlalchemy import event, select, update

from server.accounts import create_user
from server.api import one_hop
from server.api import routes as route_modules
from server.api.app import create_app
from server.db.engine import TX_OPTION, make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.db.types import utc_now
from server.models import AuthSession, Role
from server.queue.worker import Worker
from server.security.tokens import token_digest
from server.settings import Settings

USERS = {"ther_a": Role.THERAPIST, "engineer": Role.ENGINEER, "admin": Role.ADMIN}
_UNSAFE = {"POST", "PUT", "PATCH", "DELETE"}


@dataclass
class Probe:
    """Thread-pool hops and the threads of write transactions, since the last reset."""

    hops: int = 0
    writer_threads: list[int] = field(default_factory=list)

    def reset(self) -> None:
        self.hops = 0
        self.writer_threads.clear()


@dataclass
class InProcess:
    """The app, its settings and database, and the probe wired into both."""

    settings: Settings
    app: Any
    db: Database
    probe: Probe


@pytest.fixture
def service(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[InProcess]:
    settings = Settings(
        data_dir=tmp_path,
        params_checker=TEST_PARAMS_CHECKER,
        job_runner="service_runner:run_motion",
        login_burst=100_000,
        login_rate_per_s=100_000,
    )
    setup = Database(make_engine(settings))
    upgrade(setup.engine)
    with setup.transaction("durable") as session:
        for username, role in USERS.items():
            create_user(session, username, password_of(username), role, actor=None)
    setup.dispose()
    app = create_app(settings)
    db: Database = app.state.database
    probe = Probe()

    @event.listens_for(db.engine, "begin")
    def _record(connection: Any) -> None:
        if connection.get_execution_options().get(TX_OPTION, "read") != "read":
            probe.writer_threads.append(threading.get_ident())

    def counting(original: Callable[..., Any]) -> Callable[..., Any]:
        async def counted(func: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
            probe.hops += 1
            return await original(func, *args, **kwargs)

        return counted

    # every hop: anyio's (FastAPI's and Starlette's run_in_threadpool) and the direct one
    monkeypatch.setattr(anyio.to_thread, "run_sync", counting(anyio.to_thread.run_sync))
    monkeypatch.setattr(one_hop, "run_in_thread", counting(one_hop.run_in_thread))
    yield InProcess(settings, app, db, probe)
    db.dispose()


def _client(app: Any, token: str | None = None) -> httpx.AsyncClient:
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    return httpx.AsyncClient(
        transport=httpx.ASGITransport(app=app, client=("127.0.0.1", 50000)),
        base_url="http://127.0.0.1:8000/api/v1",
        headers=headers,
    )


async def _login(app: Any, username: str) -> str:
    async with _client(app) as anonymous:
        answer = await anonymous.post(
            "/auth/login", json={"username": username, "password": password_of(username)}
        )
    answer.raise_for_status()
    return answer.json()["access_token"]


def _age_login(db: Database, token: str, by: timedelta) -> None:
    """Move a login's last activity ``by`` into the past."""
    with db.transaction("write") as session:
        session.execute(
            update(AuthSession)
            .where(AuthSession.token_sha256 == token_digest(token))
            .values(last_seen_at=utc_now() - by)
        )


def _last_seen_age_s(db: Database, token: str) -> float:
    """Seconds since the login's last recorded activity."""
    with db.session("read") as session:
        seen = session.scalar(
            select(AuthSession.last_seen_at).where(AuthSession.token_sha256 == token_digest(token))
        )
    return (utc_now() - seen).total_seconds()


async def _prepared(svc: InProcess) -> dict[str, Any]:
    """A therapist with a patient, a queued job, and a solved, approved trajectory."""
    token = await _login(svc.app, "ther_a")
    async with _client(svc.app, token) as client:
        patient = (
            await client.post(
                "/patients", json={"code": "HOP-1", "height_m": 1.7, "body_mass_kg": 70}
            )
        ).json()
        solved = (
            await client.post(
                "/motions",
                json={"patient_id": patient["id"], "type": "sit", "params": {"steps": 1}},
            )
        ).json()
        await asyncio.to_thread(
            Worker(svc.db, svc.settings, runner=service_runner.run_motion).run_one
        )
        job = (await client.get(f"/jobs/{solved['job_id']}")).json()
        trajectory = (await client.get(f"/trajectories/{job['trajectory_id']}")).json()
        queued = (
            await client.post("/motions", json={"patient_id": patient["id"], "type": "stand"})
        ).json()
        more = (
            await client.post("/motions", json={"patient_id": patient["id"], "type": "stand"})
        ).json()
    return {
        "token": token,
        "patient": patient["id"],
        "trajectory": trajectory,
        "motion": queued["id"],
        "job": more["job_id"],
    }


def _write_requests(ids: dict[str, Any]) -> list[tuple[str, str, Any, int]]:
    """(method, path, body, status) of the therapist's write routes, in an order that works."""
    trajectory = ids["trajectory"]
    return [
        ("POST", "/motions", {"patient_id": ids["patient"], "type": "walk"}, 201),
        ("POST", f"/motions/{ids['motion']}/cancel", None, 200),
        ("POST", f"/jobs/{ids['job']}/cancel", None, 200),
        ("POST", "/patients", {"code": "HOP-2", "height_m": 1.6, "body_mass_kg": 60}, 201),
        ("GET", f"/patients/{ids['patient']}/export", None, 200),
        (
            "POST",
            f"/trajectories/{trajectory['id']}/approval",
            {"content_hash": trajectory["content_hash"]},
            201,
        ),
        ("POST", "/sessions", {"trajectory_id": trajectory["id"]}, 201),
        ("POST", "/auth/logout", None, 204),
    ]


def test_post_motions_costs_one_hop_and_writes_in_a_pool_thread(service: InProcess) -> None:
    """One thread-pool hop for the whole request (its response validated on the loop), and
    its write transaction is not opened on the event loop's thread."""

    async def scenario() -> tuple[int, list[int], int, dict[str, Any]]:
        loop_thread = threading.get_ident()
        token = await _login(service.app, "ther_a")
        async with _client(service.app, token) as client:
            patient = await client.post(
                "/patients", json={"code": "HOP-1", "height_m": 1.7, "body_mass_kg": 70}
            )
            service.probe.reset()
            answer = await client.post(
                "/motions", json={"patient_id": patient.json()["id"], "type": "walk"}
            )
        assert answer.status_code == 201, answer.text
        return service.probe.hops, list(service.probe.writer_threads), loop_thread, answer.json()

    hops, writers, loop_thread, motion = run_in_fresh_loop(scenario(), timeout_s=60)
    assert len(writers) == 1 and writers[0] != loop_thread
    assert hops == 1
    assert motion["type"] == "walk" and motion["job_state"] == "queued"


def test_every_write_route_costs_one_hop_off_the_loop(service: InProcess) -> None:
    """The same for each of the therapist's write routes (and the audited export)."""

    async def scenario() -> tuple[list[tuple[str, int, list[int]]], int]:
        loop_thread = threading.get_ident()
        ids = await _prepared(service)
        seen = []
        async with _client(service.app, ids["token"]) as client:
            for method, path, body, status in _write_requests(ids):
                service.probe.reset()
                answer = await client.request(method, path, json=body)
                assert answer.status_code == status, (method, path, answer.text)
                seen.append((path, service.probe.hops, list(service.probe.writer_threads)))
        return seen, loop_thread

    seen, loop_thread = run_in_fresh_loop(scenario(), timeout_s=120)
    for path, hops, writers in seen:
        assert writers and loop_thread not in writers, path
        assert hops == 1, path


async def _scheduled_session(client: httpx.AsyncClient, trajectory: dict[str, Any]) -> dict:
    """``trajectory`` approved and a session of it scheduled: the session."""
    await client.post(
        f"/trajectories/{trajectory['id']}/approval",
        json={"content_hash": trajectory["content_hash"]},
    )
    answer = await client.post("/sessions", json={"trajectory_id": trajectory["id"]})
    assert answer.status_code == 201, answer.text
    return answer.json()


class _FakeChannel:
    """The supervisor's channel, answering a heartbeat at once (no supervisor process)."""

    def call(self, command: str, **_args: Any) -> dict[str, Any]:
        assert command == "heartbeat"
        return {"expires_in_s": 1.0}


def test_the_consoles_heartbeat_costs_one_hop(service: InProcess) -> None:
    """The heartbeat a running session's console sends every 0.25 s: its session check
    reads on the loop, the channel call and nothing else runs in one hop (was three)."""
    service.app.state.supervisor = _FakeChannel()

    async def scenario() -> tuple[int, dict[str, Any]]:
        ids = await _prepared(service)
        async with _client(service.app, ids["token"]) as client:
            therapy = await _scheduled_session(client, ids["trajectory"])
            service.probe.reset()
            answer = await client.post(f"/sessions/{therapy['id']}/heartbeat")
        assert answer.status_code == 200, answer.text
        return service.probe.hops, answer.json()

    hops, heartbeat = run_in_fresh_loop(scenario(), timeout_s=120)
    assert hops == 1
    assert heartbeat == {"expires_in_s": 1.0}


class _TimedChannel:
    """The supervisor's channel, answering heartbeats at once and noting when each came."""

    def __init__(self) -> None:
        self.calls: list[float] = []

    def call(self, command: str, **_args: Any) -> dict[str, Any]:
        assert command == "heartbeat"
        self.calls.append(time.monotonic())
        return {"expires_in_s": 1.0}


def test_a_due_renewal_never_holds_up_a_robot_command(service: InProcess) -> None:
    """Behind another process's write lock, a heartbeat whose login renewal is due reaches
    the supervisor at once: the renewal runs after the command, and the heartbeats that
    follow while it waits renew nothing (one write, not one pool thread each)."""
    channel = _TimedChannel()
    service.app.state.supervisor = channel
    aged = timedelta(seconds=service.settings.session_inactivity_timeout_s / 10)
    held_s = 1.0

    async def scenario() -> tuple[list[float], list[int], list[int], str]:
        ids = await _prepared(service)
        async with _client(service.app, ids["token"]) as client:
            therapy = await _scheduled_session(client, ids["trajectory"])
            await asyncio.to_thread(_age_login, service.db, ids["token"], aged)
            holder = sqlite3.connect(service.settings.data_dir / "exo.sqlite", timeout=10)
            holder.isolation_level = None
            holder.execute("BEGIN IMMEDIATE")  # another process's writer, say a worker
            service.probe.reset()
            started = time.monotonic()
            path = f"/sessions/{therapy['id']}/heartbeat"
            first = asyncio.ensure_future(client.post(path))
            await asyncio.sleep(0.2)
            others = [await client.post(path) for _ in range(3)]  # while the renewal waits
            await asyncio.sleep(held_s - (time.monotonic() - started))
            holder.execute("ROLLBACK")
            holder.close()
            answers = [await first, *others]
        reached = [t - started for t in channel.calls]
        return reached, [a.status_code for a in answers], service.probe.writer_threads, ids["token"]

    reached, statuses, writers, token = run_in_fresh_loop(scenario(), timeout_s=120)
    assert statuses == [200] * 4
    assert len(reached) == 4 and reached[0] < 0.3, reached  # not after the held lock
    assert all(t < held_s for t in reached), reached
    assert len(writers) == 1  # the first heartbeat's renewal; the others skipped theirs
    assert _last_seen_age_s(service.db, token) < aged.total_seconds() / 2  # it landed


def test_a_due_renewal_runs_in_the_routes_own_hop(service: InProcess) -> None:
    """A login whose last activity is older than a twentieth of the inactivity timeout is
    renewed by a write route in the route's hop: still one hop, both writes in one pool
    thread."""
    aged = timedelta(seconds=service.settings.session_inactivity_timeout_s / 10)

    async def scenario() -> tuple[int, list[int], int, str]:
        loop_thread = threading.get_ident()
        token = await _login(service.app, "ther_a")
        async with _client(service.app, token) as client:
            patient = await client.post(
                "/patients", json={"code": "HOP-1", "height_m": 1.7, "body_mass_kg": 70}
            )
            await asyncio.to_thread(_age_login, service.db, token, aged)
            service.probe.reset()
            answer = await client.post(
                "/motions", json={"patient_id": patient.json()["id"], "type": "walk"}
            )
        assert answer.status_code == 201, answer.text
        return service.probe.hops, list(service.probe.writer_threads), loop_thread, token

    hops, writers, loop_thread, token = run_in_fresh_loop(scenario(), timeout_s=60)
    assert hops == 1
    assert len(writers) == 2 and len(set(writers)) == 1 and writers[0] != loop_thread
    assert _last_seen_age_s(service.db, token) < aged.total_seconds() / 2


@pytest.mark.parametrize(
    "username, body, status",
    [
        ("engineer", {"patient_id": 1, "type": "walk"}, 403),  # the role check refuses
        ("ther_a", {"patient_id": 1, "type": "fly"}, 422),  # the body refuses
    ],
)
def test_a_due_renewal_still_runs_when_the_route_does_not(
    service: InProcess, username: str, body: dict[str, Any], status: int
) -> None:
    """Refused before the route ran, the request still renews its login (in a hop of its
    own, off the loop), as it did before renewals were deferred to the route's hop."""
    aged = timedelta(seconds=service.settings.session_inactivity_timeout_s / 10)

    async def scenario() -> tuple[int, list[int], int, str]:
        loop_thread = threading.get_ident()
        token = await _login(service.app, username)
        await asyncio.to_thread(_age_login, service.db, token, aged)
        service.probe.reset()
        async with _client(service.app, token) as client:
            answer = await client.post("/motions", json=body)
        assert answer.status_code == status, answer.text
        return service.probe.hops, list(service.probe.writer_threads), loop_thread, token

    hops, writers, loop_thread, token = run_in_fresh_loop(scenario(), timeout_s=60)
    assert hops == 1
    assert len(writers) == 1 and writers[0] != loop_thread
    assert _last_seen_age_s(service.db, token) < aged.total_seconds() / 2


def test_no_route_that_changes_anything_is_a_sync_route() -> None:
    """A sync route costs two hops (the route and its response validation): every POST,
    PUT, PATCH and DELETE route of every router is async, natively (the stops, on the
    loop) or as an ``@in_one_hop`` route (its body in one hop)."""
    unsafe = []
    for info in pkgutil.iter_modules(route_modules.__path__):
        module = importlib.import_module(f"{route_modules.__name__}.{info.name}")
        router = getattr(module, "router", None)
        for route in router.routes if router is not None else []:
            if isinstance(route, APIRoute) and route.methods & _UNSAFE:
                unsafe.append(route)
    assert len(unsafe) >= 20
    sync = [route.path for route in unsafe if not inspect.iscoroutinefunction(route.endpoint)]
    assert sync == []


def test_the_direct_hop_runs_in_a_pool_thread_on_a_limiter_token() -> None:
    """``run_in_thread`` keeps ``anyio.to_thread.run_sync``'s contract: the call runs in
    another thread, in a copy of the caller's context, on one of the default limiter's
    tokens (returned after), its result or error handed back; with no token free it waits
    in ``anyio.to_thread.run_sync`` for one."""
    request_id: contextvars.ContextVar[str] = contextvars.ContextVar("request_id")

    def in_thread(seen: list[Any], limiter: Any) -> str:
        seen.append((threading.get_ident(), request_id.get(), limiter.borrowed_tokens))
        return "done"

    def failing() -> None:
        raise LookupError("from the thread")

    async def scenario() -> tuple[list[Any], int, int, list[Any], int]:
        limiter = anyio.to_thread.current_default_thread_limiter()
        request_id.set("r-1")
        seen: list[Any] = []
        assert await one_hop.run_in_thread(in_thread, seen, limiter) == "done"
        with pytest.raises(LookupError, match="from the thread"):
            await one_hop.run_in_thread(failing)
        after = limiter.borrowed_tokens
        # every token taken: the call waits for one (here the limiter grows by one)
        fallback: list[Any] = []
        limiter.total_tokens, saved = 1, limiter.total_tokens
        blocker = object()
        limiter.acquire_on_behalf_of_nowait(blocker)
        waiting = asyncio.ensure_future(one_hop.run_in_thread(in_thread, fallback, limiter))
        await asyncio.sleep(0.05)
        assert not fallback and not waiting.done()
        limiter.release_on_behalf_of(blocker)
        await waiting
        limiter.total_tokens = saved
        return seen, threading.get_ident(), after, fallback, limiter.borrowed_tokens

    seen, loop_thread, after, fallback, left = run_in_fresh_loop(scenario())
    assert len(seen) == 1 and seen[0][0] != loop_thread
    assert seen[0][1:] == ("r-1", 1)  # the caller's context; one token borrowed
    assert after == 0 and left == 0  # returned, after a result and after an error
    assert len(fallback) == 1 and fallback[0][1:] == ("r-1", 1)


def test_a_read_route_reads_in_the_logins_transaction_and_a_write_holds_no_read(
    service: InProcess,
) -> None:
    """The console's polled reads: the login lookup and the route's reads are one read
    transaction, one statement for the login and one for the object with its access
    check. A write route's hop holds no connection of the lookup: when its write
    transaction begins, its own is the only one checked out of the pool."""
    statements: list[str] = []
    checked_out_at_write: list[int] = []

    @event.listens_for(service.db.engine, "before_cursor_execute")
    def _statement(_conn: Any, _cursor: Any, sql: str, *_args: Any) -> None:
        statements.append(sql.split()[0].upper())  # BEGIN too (server/db/engine.py)

    @event.listens_for(service.db.engine, "begin")
    def _begin(connection: Any) -> None:
        if connection.get_execution_options().get(TX_OPTION, "read") != "read":
            checked_out_at_write.append(service.db.engine.pool.checkedout())

    async def scenario() -> dict[str, list[str]]:
        ids = await _prepared(service)
        seen = {}
        async with _client(service.app, ids["token"]) as client:
            for path in (f"/patients/{ids['patient']}", f"/jobs/{ids['job']}", "/patients"):
                statements.clear()
                answer = await client.get(path)
                assert answer.status_code == 200, answer.text
                seen[path] = list(statements)
            checked_out_at_write.clear()
            answer = await client.post("/motions", json={"patient_id": ids["patient"]})
            assert answer.status_code == 422  # no type: refused before the route
            answer = await client.post(
                "/motions", json={"patient_id": ids["patient"], "type": "walk"}
            )
            assert answer.status_code == 201, answer.text
        return seen

    seen = run_in_fresh_loop(scenario(), timeout_s=60)
    assert all(reads == ["BEGIN", "SELECT", "SELECT"] for reads in seen.values()), seen
    assert checked_out_at_write == [1]
