"""The Core reads of the API's hot paths against the ORM reads they replace, on real
databases: the login lookup (:mod:`server.api.login`), a job's row
(:func:`server.api.access.job_row_for`) and a patient's rows
(:func:`server.api.access.patient_rows_for`, :func:`~server.api.access.assigned_patient_rows`)."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import FrozenInstanceError
from datetime import timedelta
from pathlib import Path
from typing import Any

import psycopg
import pytest
from service_harness import postgres_database, require_postgres
from sqlalchemy import event, select, update

from server.accounts import create_user
from server.api import access
from server.api.login import ENDED, EXPIRED, Login, find_login, login_refusal
from server.api.routes.jobs import job_public
from server.api.routes.patients import rows_public, to_public
from server.api.schemas.jobs import JobPublic
from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.db.types import utc_now
from server.errors import NotFound
from server.models import (
    AuthSession,
    Job,
    JobState,
    MotionRequest,
    MotionType,
    Patient,
    Role,
    Trajectory,
    User,
)
from server.security.tokens import token_digest
from server.settings import Settings

TIMEOUT_S = 900.0


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def db(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Database]:
    """A migrated database with a therapist, an engineer and an admin, one login each
    (token ``token-<name>``), and a patient of the therapist with two jobs, the first of
    which has a trajectory, progress and an error."""
    if request.param == "postgres":
        require_postgres()
        with postgres_database() as url:
            yield from _seeded(url, tmp_path)
    else:
        yield from _seeded(None, tmp_path)


def _seeded(url: str | None, tmp_path: Path) -> Iterator[Database]:
    database = Database(make_engine(Settings(data_dir=tmp_path, database_url=url)))
    upgrade(database.engine)
    with database.transaction("durable") as session:
        users = {
            name: create_user(session, name, f"{name}-password-long", role, actor=None)
            for name, role in (
                ("ther", Role.THERAPIST),
                ("other", Role.THERAPIST),
                ("eng", Role.ENGINEER),
                ("admin", Role.ADMIN),
            )
        }
        session.flush()
        for name, user in users.items():
            token = f"token-{name}"
            session.add(
                AuthSession(
                    user_id=user.id, token_sha256=token_digest(token), csrf_token=f"csrf-{name}"
                )
            )
        patient = Patient(code="P-1", height_m=1.7, body_mass_kg=70.0)
        patient.therapists.append(users["ther"])
        session.add(patient)
        session.flush()
        for index in range(2):
            motion = MotionRequest(
                patient_id=patient.id,
                type=MotionType.WALK,
                params={},
                requested_by_id=users["ther"].id,
            )
            session.add(motion)
            session.flush()
            job = Job(motion_request_id=motion.id)
            if index == 0:
                job.state = JobState.FAILED
                job.progress = {"iteration": 7, "cost": 1.5, "feasibility": 0.0, "fraction": 0.5}
                job.error = {"type": "x", "message": "y"}
                job.attempts = 2
            session.add(job)
            session.flush()
            if index == 0:
                session.add(
                    Trajectory(
                        job_id=job.id,
                        patient_id=patient.id,
                        file=b"x",
                        content_hash="0" * 64,
                        summary={},
                        validation={},
                        validation_passed=True,
                        series=b"",
                    )
                )
    yield database
    database.dispose()


def _login(db: Database, name: str) -> Login | None:
    with db.session("read") as session:
        return find_login(session.connection(), token_digest(f"token-{name}"))


def test_the_login_lookup_reads_what_the_orm_reads(db: Database) -> None:
    for name in ("ther", "eng", "admin"):
        login = _login(db, name)
        with db.session("read") as session:
            orm = (
                session.query(AuthSession)
                .filter_by(token_sha256=token_digest(f"token-{name}"))
                .one()
            )
            assert (login.id, login.csrf_token, login.last_seen_at, login.revoked_at) == (
                orm.id,
                orm.csrf_token,
                orm.last_seen_at,
                orm.revoked_at,
            )
            user = orm.user
            assert (
                login.user.id,
                login.user.username,
                login.user.role,
                login.user.active,
                login.user.must_change_password,
                login.user.created_at,
            ) == (
                user.id,
                user.username,
                user.role,
                user.active,
                user.must_change_password,
                user.created_at,
            )
        assert isinstance(login.user.role, Role)
        assert login.last_seen_at.tzinfo is not None  # UTC-aware, as the ORM's
        assert login_refusal(login, utc_now(), TIMEOUT_S) is None
    assert _login(db, "nobody") is None
    assert login_refusal(None, utc_now(), TIMEOUT_S) == ENDED
    with pytest.raises(FrozenInstanceError):
        login.user.role = Role.ADMIN  # type: ignore[misc]  # a value: a route cannot edit it
    assert not hasattr(login.user, "password_hash")
    assert login.csrf_token not in repr(login)  # a secret stays out of logs and tracebacks


def test_a_revoked_login_a_deactivated_user_and_an_idle_login_are_refused(db: Database) -> None:
    now = utc_now()
    assert (
        login_refusal(_login(db, "ther"), now + timedelta(seconds=TIMEOUT_S + 1), TIMEOUT_S)
        == EXPIRED
    )
    assert (
        login_refusal(_login(db, "ther"), now + timedelta(seconds=TIMEOUT_S - 5), TIMEOUT_S) is None
    )
    with db.transaction() as session:
        session.execute(
            update(AuthSession).where(AuthSession.csrf_token == "csrf-eng").values(revoked_at=now)
        )
        session.execute(update(User).where(User.username == "admin").values(active=False))
    assert login_refusal(_login(db, "eng"), now, TIMEOUT_S) == ENDED
    assert login_refusal(_login(db, "admin"), now, TIMEOUT_S) == ENDED
    assert login_refusal(_login(db, "ther"), now, TIMEOUT_S) is None


def test_a_job_s_core_row_answers_as_its_orm_object(db: Database) -> None:
    ther, other, eng, admin = (_login(db, name).user for name in ("ther", "other", "eng", "admin"))
    with db.session("read") as session:
        job_ids = session.scalars(
            Job.__table__.select().with_only_columns(Job.id).order_by(Job.id)
        ).all()
        assert len(job_ids) == 2
        for job_id in job_ids:
            for caller in (ther, eng):
                row = access.job_row_for(session.connection(), caller, job_id)
                assert JobPublic.model_validate(row) == job_public(
                    access.job_for(session, caller, job_id)
                )
        first = JobPublic.model_validate(access.job_row_for(session.connection(), ther, job_ids[0]))
        assert first.trajectory_id is not None and first.progress.iteration == 7
        assert first.error == {"type": "x", "message": "y"} and first.state == JobState.FAILED
        assert (
            JobPublic.model_validate(
                access.job_row_for(session.connection(), ther, job_ids[1])
            ).trajectory_id
            is None
        )
        # out of reach answers like an unknown id: another therapist, an admin, no such job
        for caller, job_id in (
            (other, job_ids[0]),
            (admin, job_ids[0]),
            (ther, 10_000),
            (eng, 10_000),
        ):
            with pytest.raises(NotFound):
                access.job_row_for(session.connection(), caller, job_id)
            if job_id != 10_000:
                with pytest.raises(NotFound):
                    access.job_for(session, caller, job_id)


def test_a_patient_s_core_rows_answer_as_its_orm_object(db: Database) -> None:
    ther, other, eng, admin = (_login(db, name).user for name in ("ther", "other", "eng", "admin"))
    with db.transaction() as session:  # a second patient of "ther", shared with "other"
        shared = Patient(code="P-2", height_m=1.6, body_mass_kg=55.0)
        shared.therapists.extend(session.get(User, caller.id) for caller in (other, ther))
        session.add(shared)
        session.add(Patient(code="P-3", height_m=1.8, body_mass_kg=90.0))  # nobody's
    with db.session("read") as session:
        orm = {p.code: p for p in session.scalars(select(Patient).order_by(Patient.id))}
        expected = {code: to_public(patient) for code, patient in orm.items()}
        assert expected["P-2"].therapist_ids == sorted([ther.id, other.id])
        connection = session.connection()
        assert rows_public(access.assigned_patient_rows(connection, ther)) == [
            expected["P-1"],
            expected["P-2"],
        ]
        assert rows_public(access.assigned_patient_rows(connection, other)) == [expected["P-2"]]
        assert rows_public(access.assigned_patient_rows(connection, eng)) == []
        for code in ("P-1", "P-2"):
            rows = access.patient_rows_for(connection, ther, orm[code].id)
            assert rows_public(rows) == [expected[code]]
        assert expected["P-1"].created_at.tzinfo is not None  # UTC-aware, as the ORM's
        # out of reach answers like an unknown id: another therapist's, nobody's, an
        # engineer or an admin, no such patient
        for caller, code in ((other, "P-1"), (ther, "P-3"), (eng, "P-1"), (admin, "P-1")):
            with pytest.raises(NotFound):
                access.patient_rows_for(connection, caller, orm[code].id)
            with pytest.raises(NotFound):
                access.patient_for(session, caller, orm[code].id)
        with pytest.raises(NotFound):
            access.patient_rows_for(connection, ther, 10_000)


@pytest.mark.postgres
def test_an_object_gone_between_its_check_and_its_load_is_not_found(tmp_path: Path) -> None:
    """PostgreSQL's READ COMMITTED lets another transaction delete a patient after the
    access check read it and before the write loads it: the write answers 404, not a 500
    on ``None``. (SQLite's write transactions hold the write lock from their BEGIN.)"""
    require_postgres()
    with postgres_database() as url:
        database = next(_seeded(url, tmp_path))
        ther = _login(database, "ther").user
        with database.transaction() as session:  # a patient nothing refers to but its therapist
            lone = Patient(code="P-GONE", height_m=1.6, body_mass_kg=55.0)
            lone.therapists.append(session.get(User, ther.id))
            session.add(lone)
            session.flush()
            patient_id = lone.id
        dsn = url.replace("postgresql+psycopg://", "postgresql://")
        armed: list[bool] = []

        def delete_after_the_check(*_args: Any) -> None:
            if armed and armed.pop():  # once: right after the access check's statement
                with psycopg.connect(dsn, autocommit=True) as other:
                    other.execute(
                        "DELETE FROM patient_therapists WHERE patient_id = %s", (patient_id,)
                    )
                    other.execute("DELETE FROM patients WHERE id = %s", (patient_id,))

        event.listen(database.engine, "after_cursor_execute", delete_after_the_check)
        try:
            with database.transaction("write") as session:
                access.patient_rows_for(session.connection(), ther, patient_id)  # reaches it
                armed.append(True)
                with pytest.raises(NotFound):
                    access.patient_for(session, ther, patient_id)
                assert not armed  # the deletion ran between the check and the load
        finally:
            event.remove(database.engine, "after_cursor_execute", delete_after_the_check)
            database.dispose()
