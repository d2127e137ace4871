"""The audit trail: append-only in the database, and any altered row breaks the chain."""

from __future__ import annotations

import sqlite3
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from service_harness import (
    Service,
    password_of,
    postgres_database,
    prepare_service,
    require_postgres,
)
from sqlalchemy.exc import DatabaseError

from server.accounts import create_user
from server.audit import chain
from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.models import Role
from server.settings import Settings


def _db_file(service: Service) -> str:
    return service.settings.resolved_database_url.removeprefix("sqlite:///")


@pytest.fixture(scope="module")
def audited(service: Service) -> Service:
    """A few audited events: logins (one failed), a user creation, a password change."""
    with service.login("admin") as admin:
        admin.post(
            "/users",
            json={"username": "nurse", "password": password_of("nurse"), "role": "therapist"},
        ).raise_for_status()
    with service.login("ther_a"):
        pass
    service.login("ther_b").close()
    httpx.post(f"{service.url}/api/v1/auth/login", json={"username": "ther_b", "password": "no"})
    return service


def test_logins_and_user_changes_are_audited_without_secrets(audited: Service) -> None:
    with audited.login("admin") as admin:
        entries = admin.get("/audit", params={"limit": 1000}).json()
        assert admin.get("/audit/verify").json()["ok"] is True
    actions = [e["action"] for e in entries]
    assert {"user.create", "login", "login.failed"} <= set(actions)
    assert not any(password_of("nurse") in str(e) for e in entries)
    log = (audited.data_dir / "server.log").read_text()
    assert password_of("ther_a") not in log and "Bearer" not in log


def test_updates_and_deletes_are_refused_by_the_database(audited: Service) -> None:
    db = audited.database()
    for statement in (
        "UPDATE audit_log SET action = 'x' WHERE id = 1",
        "DELETE FROM audit_log WHERE id = 1",
    ):
        with pytest.raises(DatabaseError, match="append-only"), db.transaction() as session:
            session.connection().exec_driver_sql(statement)
    db.dispose()


@pytest.mark.parametrize(
    "tamper",
    [
        'UPDATE audit_log SET details = \'{"role": "engineer"}\' WHERE id = 2',
        "UPDATE audit_log SET actor = 'someone-else' WHERE id = 2",
        "DELETE FROM audit_log WHERE id = 2",
    ],
    ids=["details", "actor", "deleted"],
)
def test_altering_one_row_is_detected(audited: Service, tmp_path: Path, tamper: str) -> None:
    copy = tmp_path / "copy.sqlite"
    with sqlite3.connect(_db_file(audited)) as source, sqlite3.connect(copy) as target:
        source.backup(target)
    with sqlite3.connect(copy) as conn:
        conn.execute("DROP TRIGGER audit_log_no_update")  # an attacker with the file can
        conn.execute("DROP TRIGGER audit_log_no_delete")
        conn.execute(tamper)
    db = Database(make_engine(Settings(data_dir=tmp_path, database_url=f"sqlite:///{copy}")))
    with db.session() as session:
        report = chain.verify(session)
    db.dispose()
    assert not report.ok and report.first_bad_id in (2, 3)
    cli = subprocess.run(
        [sys.executable, "-m", "server.cli", "audit", "verify"],
        env={**audited.env, "EXO_DATABASE_URL": f"sqlite:///{copy}"},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert cli.returncode == 2 and "audit entry" in cli.stderr


def test_the_api_reports_a_tampered_chain(audited: Service) -> None:
    with sqlite3.connect(_db_file(audited)) as conn:
        conn.execute("DROP TRIGGER audit_log_no_update")
        conn.execute("UPDATE audit_log SET target = 'user:999' WHERE id = 1")
    with audited.login("admin") as admin:
        report = admin.get("/audit/verify").json()
    assert report == {
        "ok": False,
        "entries": report["entries"],
        "first_bad_id": 1,
        "reason": "entry_hash does not match the entry's content",
    }


@pytest.fixture
def fresh(tmp_path: Path) -> Iterator[Service]:
    """A server of its own: these tests remove audit rows."""
    svc = prepare_service(tmp_path)
    svc.start_server()
    yield svc
    svc.stop()


@pytest.mark.parametrize(
    "removal",
    ["DELETE FROM audit_log WHERE id = (SELECT max(id) FROM audit_log)", "DELETE FROM audit_log"],
    ids=["newest", "all"],
)
def test_removing_the_newest_entries_is_detected(fresh: Service, removal: str) -> None:
    with fresh.login("admin") as admin:
        newest = admin.get("/audit", params={"limit": 1000}).json()[-1]["id"]
        assert admin.get("/audit/verify").json()["ok"] is True
        with sqlite3.connect(_db_file(fresh)) as conn:
            conn.execute("DROP TRIGGER audit_log_no_delete")  # an attacker with the file can
            conn.execute(removal)
        report = admin.get("/audit/verify").json()
    assert report["ok"] is False and report["first_bad_id"] == newest, report
    assert "anchored chain head" in report["reason"]
    cli = subprocess.run(
        [sys.executable, "-m", "server.cli", "audit", "verify"],
        env=fresh.env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert cli.returncode == 2 and f"audit entry {newest}" in cli.stderr, cli.stderr


@pytest.mark.postgres
def test_truncate_is_refused_on_postgresql(tmp_path: Path) -> None:
    require_postgres()
    with postgres_database() as url:
        db = Database(make_engine(Settings(data_dir=tmp_path, database_url=url)))
        upgrade(db.engine)
        with db.transaction("durable") as session:
            create_user(session, "someone", password_of("someone"), Role.ADMIN, actor=None)
        with pytest.raises(DatabaseError, match="append-only"), db.transaction() as session:
            session.connection().exec_driver_sql("TRUNCATE audit_log")
        db.dispose()
