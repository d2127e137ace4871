"""A database lock held too long by another transaction answers 503 ``database_busy``
within the configured wait, on SQLite (``busy_timeout``, a writer) and PostgreSQL (the read
transactions' ``lock_timeout``: a read on the event loop behind an ACCESS EXCLUSIVE lock),
and the next request after the lock is released succeeds; PostgreSQL's writes keep waiting
as before, and the database URL's own connect timeout wins."""

from __future__ import annotations

import sqlite3
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import psycopg
import pytest
from fresh_loop import run_in_fresh_loop
from psycopg.errors import LockNotAvailable
from service_harness import TEST_PARAMS_CHECKER, password_of, postgres_database, require_postgres
from sqlalchemy import event, text
from sqlalchemy.exc import OperationalError

from server.accounts import create_user
from server.api.app import create_app
from server.db.engine import gave_up_on_a_lock, lost_the_database, make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.models import Role
from server.settings import Settings

WAIT_MS = 300  # the lock wait allowed in these tests
PATIENT = {"height_m": 1.7, "body_mass_kg": 70.0}


def _app(tmp_path: Path, url: str | None) -> Any:
    settings = Settings(
        data_dir=tmp_path,
        database_url=url,
        params_checker=TEST_PARAMS_CHECKER,
        sqlite_busy_timeout_ms=WAIT_MS,
        postgres_read_lock_timeout_ms=WAIT_MS,
        login_burst=100_000,
        login_rate_per_s=100_000,
    )
    setup = Database(make_engine(settings))
    upgrade(setup.engine)
    with setup.transaction("durable") as session:
        create_user(session, "ther_a", password_of("ther_a"), Role.THERAPIST, actor=None)
    setup.dispose()
    return create_app(settings)


async def _token(client: httpx.AsyncClient) -> str:
    answer = await client.post(
        "/auth/login", json={"username": "ther_a", "password": password_of("ther_a")}
    )
    answer.raise_for_status()
    return answer.json()["access_token"]


def _client(app: Any) -> httpx.AsyncClient:
    return httpx.AsyncClient(
        transport=httpx.ASGITransport(app=app, client=("127.0.0.1", 50000)),
        base_url="http://127.0.0.1:8000/api/v1",
    )


async def _timed(client: httpx.AsyncClient, method: str, path: str, **kwargs: Any) -> Any:
    started = time.monotonic()
    answer = await client.request(method, path, **kwargs)
    return answer, time.monotonic() - started


def _assert_busy(answer: httpx.Response, took_s: float) -> None:
    assert answer.status_code == 503, answer.text
    assert answer.json()["code"] == "database_busy"
    assert answer.headers["Retry-After"] == "1"
    assert WAIT_MS / 1000 * 0.9 <= took_s < WAIT_MS / 1000 + 2.0, took_s


@pytest.fixture
def sqlite_app(tmp_path: Path) -> Iterator[Any]:
    app = _app(tmp_path, None)
    yield app
    app.state.database.dispose()


def test_a_write_behind_another_process_s_sqlite_lock_answers_503(
    sqlite_app: Any, tmp_path: Path
) -> None:
    async def scenario() -> None:
        async with _client(sqlite_app) as client:
            client.headers["Authorization"] = f"Bearer {await _token(client)}"
            holder = sqlite3.connect(tmp_path / "exo.sqlite", isolation_level=None)
            try:
                holder.execute("BEGIN IMMEDIATE")  # another process's writer, say a worker
                answer, took_s = await _timed(
                    client, "POST", "/patients", json={"code": "BUSY-1", **PATIENT}
                )
                _assert_busy(answer, took_s)
                reading, _ = await _timed(client, "GET", "/patients")  # WAL: reads never wait
                assert reading.status_code == 200 and reading.json() == []  # nothing written
            finally:
                holder.execute("ROLLBACK")
                holder.close()
            created = await client.post("/patients", json={"code": "BUSY-1", **PATIENT})
            assert created.status_code == 201, created.text

    run_in_fresh_loop(scenario(), timeout_s=60)


@pytest.mark.postgres
def test_a_read_behind_an_access_exclusive_lock_answers_503_on_postgres(tmp_path: Path) -> None:
    require_postgres()
    with postgres_database() as url:
        app = _app(tmp_path, url)
        dsn = url.replace("postgresql+psycopg://", "postgresql://")

        async def scenario() -> None:
            async with _client(app) as client:
                client.headers["Authorization"] = f"Bearer {await _token(client)}"
                assert (await client.get("/auth/me")).status_code == 200
                with psycopg.connect(dsn) as holder:  # a migration's ALTER, say
                    holder.execute("LOCK TABLE auth_sessions IN ACCESS EXCLUSIVE MODE")
                    answer, took_s = await _timed(client, "GET", "/auth/me")
                    _assert_busy(answer, took_s)
                    holder.rollback()
                answer = await client.get("/auth/me")
                assert answer.status_code == 200, answer.text

        db: Database = app.state.database
        try:
            with db.session("read") as session:  # checked first: without it the test hangs
                assert session.execute(text("SHOW lock_timeout")).scalar() == f"{WAIT_MS}ms"
            with db.transaction("write") as session:  # writes wait on their locks as before
                assert session.execute(text("SHOW lock_timeout")).scalar() == "0"
            run_in_fresh_loop(scenario(), timeout_s=60)
        finally:
            db.dispose()


@pytest.mark.postgres
def test_the_urls_connect_timeout_wins_and_settings_fill_it_in(tmp_path: Path) -> None:
    require_postgres()
    with postgres_database() as url:
        for query, expected in (("", 7), ("?connect_timeout=30", "30")):
            engine = make_engine(
                Settings(data_dir=tmp_path, database_url=url + query, postgres_connect_timeout_s=7)
            )
            seen: dict[str, Any] = {}

            def _capture(
                _dialect: Any, _record: Any, _args: Any, params: dict, seen: dict = seen
            ) -> None:
                seen.update(params)

            event.listen(engine, "do_connect", _capture)

            with engine.connect() as connection:
                connection.execute(text("SELECT 1"))
            engine.dispose()
            assert seen["connect_timeout"] == expected


def _raised(statement: Callable[[], object]) -> OperationalError:
    try:
        statement()
    except (sqlite3.Error, psycopg.Error) as error:
        return OperationalError("the statement", {}, error)
    raise AssertionError("the statement did not fail")


def test_only_a_lock_given_up_on_is_busy_and_only_a_file_out_of_reach_is_lost(
    tmp_path: Path,
) -> None:
    holder = sqlite3.connect(tmp_path / "x.sqlite", isolation_level=None)
    waiter = sqlite3.connect(tmp_path / "x.sqlite", isolation_level=None, timeout=0)
    holder.execute("BEGIN IMMEDIATE")
    busy = _raised(lambda: waiter.execute("BEGIN IMMEDIATE"))
    assert gave_up_on_a_lock(busy) and not lost_the_database(busy)
    holder.execute("ROLLBACK")
    missing_table = _raised(lambda: waiter.execute("SELECT * FROM nothing"))
    assert not gave_up_on_a_lock(missing_table) and not lost_the_database(missing_table)
    unopenable = _raised(lambda: sqlite3.connect(tmp_path).execute("SELECT 1"))  # a folder
    assert not gave_up_on_a_lock(unopenable) and lost_the_database(unopenable)
    holder.close()
    waiter.close()
    assert gave_up_on_a_lock(OperationalError("the statement", {}, LockNotAvailable()))
    refused = OperationalError("the statement", {}, psycopg.OperationalError("refused"))
    assert not gave_up_on_a_lock(refused) and lost_the_database(refused)


def _deadlock(dsn: str) -> psycopg.Error:
    """A real deadlock: two transactions each update the row the other holds."""
    with psycopg.connect(dsn, autocommit=True) as setup:
        setup.execute("CREATE TABLE pair (id int PRIMARY KEY, n int)")
        setup.execute("INSERT INTO pair VALUES (1, 0), (2, 0)")
    first, second = psycopg.connect(dsn), psycopg.connect(dsn)
    failures: list[psycopg.Error] = []

    def update(connection: psycopg.Connection, other_row: int) -> None:
        try:
            connection.execute("UPDATE pair SET n = n + 1 WHERE id = %s", (other_row,))
        except psycopg.Error as error:
            failures.append(error)
        finally:
            connection.rollback()

    try:
        first.execute("UPDATE pair SET n = 1 WHERE id = 1")
        second.execute("UPDATE pair SET n = 1 WHERE id = 2")
        crossing = threading.Thread(target=update, args=(first, 2))
        crossing.start()
        time.sleep(0.2)  # the first waits on row 2; the second now closes the cycle
        update(second, 1)
        crossing.join(10)
    finally:
        first.close()
        second.close()
    assert len(failures) == 1, failures  # PostgreSQL aborts one of the two
    return failures[0]


@pytest.mark.postgres
def test_postgres_refusals_are_told_apart_on_real_errors(tmp_path: Path) -> None:
    require_postgres()
    with postgres_database() as url:
        dsn = url.replace("postgresql+psycopg://", "postgresql://")
        deadlock = OperationalError("the statement", {}, _deadlock(dsn))
        assert deadlock.orig.sqlstate == "40P01"
        assert gave_up_on_a_lock(deadlock) and not lost_the_database(deadlock)

        engine = make_engine(Settings(data_dir=tmp_path, database_url=url))
        try:
            with engine.connect() as connection:
                connection.execute(text("SET statement_timeout = 50"))
                with pytest.raises(OperationalError) as cancelled:
                    connection.execute(text("SELECT pg_sleep(1)"))
        finally:
            engine.dispose()
        assert cancelled.value.orig.sqlstate == "57014"  # a statement's own timeout: neither
        assert not gave_up_on_a_lock(cancelled.value) and not lost_the_database(cancelled.value)

    for gone in (url, "postgresql+psycopg://postgres@127.0.0.1:1/exo"):  # dropped; no server
        engine = make_engine(
            Settings(data_dir=tmp_path, database_url=gone, postgres_connect_timeout_s=2)
        )
        try:
            with pytest.raises(OperationalError) as unreachable:
                engine.connect()
        finally:
            engine.dispose()
        assert lost_the_database(unreachable.value) and not gave_up_on_a_lock(unreachable.value)
