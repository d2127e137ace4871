"""Claim and lease semantics of :mod:`server.queue.claims`, in-process on real databases."""

from __future__ import annotations

from collections.abc import Iterator
from datetime import timedelta
from pathlib import Path

import pytest
from service_harness import postgres_database, require_postgres
from sqlalchemy import update

from server.db.engine import make_engine
from server.db.migrate import upgrade
from server.db.sessions import Database
from server.db.types import utc_now
from server.errors import Conflict, LeaseLost
from server.models import Job, JobState, MotionRequest, MotionType, Patient, Trajectory
from server.queue import claims
from server.settings import Settings

LEASE_S = 30.0


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def db(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Database]:
    """A migrated database with two queued jobs (ids 1 and 2)."""
    if request.param == "postgres":
        require_postgres()
        with postgres_database() as url:
            yield from _seeded(Settings(data_dir=tmp_path, database_url=url))
    else:
        yield from _seeded(Settings(data_dir=tmp_path))


def _seeded(settings: Settings) -> Iterator[Database]:
    database = Database(make_engine(settings))
    upgrade(database.engine)
    with database.transaction() as session:
        patient = Patient(code="C-1", height_m=1.7, body_mass_kg=70.0)
        session.add(patient)
        session.flush()
        for _ in range(2):
            motion = MotionRequest(patient_id=patient.id, type=MotionType.SIT, params={})
            session.add(motion)
            session.flush()
            session.add(Job(motion_request_id=motion.id))
    yield database
    database.dispose()


def _claim(db: Database, worker: str) -> claims.Claim | None:
    with db.transaction() as session:
        return claims.claim_next(session, worker, lease_s=LEASE_S, max_attempts=3)


def _expire(db: Database, job_id: int) -> None:
    with db.transaction() as session:
        session.execute(
            update(Job)
            .where(Job.id == job_id)
            .values(lease_expires_at=utc_now() - timedelta(seconds=1))
        )


def _trajectory(claim: claims.Claim) -> Trajectory:
    return Trajectory(
        job_id=claim.job_id,
        patient_id=claim.patient_id,
        file=b"x",
        content_hash="0" * 64,
        summary={},
        validation={"passed": True},
        validation_passed=True,
        series=b"",
    )


def test_claims_go_oldest_first_and_a_live_lease_is_respected(db: Database) -> None:
    first, second = _claim(db, "w1"), _claim(db, "w2")
    assert (first.job_id, second.job_id) == (1, 2)
    assert _claim(db, "w3") is None  # both leases are live
    _expire(db, 1)
    again = _claim(db, "w3")
    assert (again.job_id, again.attempt) == (1, 2)
    assert again.lease_token != first.lease_token


def test_a_worker_presumed_dead_cannot_store_or_heartbeat(db: Database) -> None:
    stale = _claim(db, "w1")
    _expire(db, stale.job_id)
    fresh = _claim(db, "w2")
    with pytest.raises(LeaseLost), db.transaction() as session:
        claims.complete(session, stale, "w1", _trajectory(stale))
    with pytest.raises(LeaseLost), db.transaction() as session:
        claims.heartbeat(session, stale.job_id, stale.lease_token, "w1", lease_s=1, progress=None)
    with db.transaction() as session:
        claims.complete(session, fresh, "w2", _trajectory(fresh))
    with db.session() as session:
        job = session.get(Job, fresh.job_id)
        assert job.state == JobState.SUCCEEDED and job.trajectory_id is not None


def test_heartbeat_renews_the_lease_and_reports_cancellation(db: Database) -> None:
    claim = _claim(db, "w1")
    with db.transaction() as session:
        claims.request_cancel(session, session.get(Job, claim.job_id))
    with db.transaction() as session:
        cancel = claims.heartbeat(
            session,
            claim.job_id,
            claim.lease_token,
            "w1",
            lease_s=LEASE_S,
            progress={"iteration": 4},
        )
    assert cancel is True
    with db.session() as session:
        job = session.get(Job, claim.job_id)
        assert job.progress == {"iteration": 4} and job.progress_seq == 1
        assert job.lease_expires_at > utc_now() + timedelta(seconds=LEASE_S - 5)


@pytest.mark.postgres
def test_postgres_claims_skip_rows_locked_by_another_claim(tmp_path: Path) -> None:
    """Two claims in open transactions: the second takes job 2 at once, not waiting on 1."""
    require_postgres()
    with postgres_database() as url:
        for database in _seeded(Settings(data_dir=tmp_path, database_url=url)):
            with database.session("write") as first, database.session("write") as second:
                one = claims.claim_next(first, "w1", lease_s=LEASE_S, max_attempts=3)
                second.connection().exec_driver_sql("SET lock_timeout = '2s'")
                two = claims.claim_next(second, "w2", lease_s=LEASE_S, max_attempts=3)
                assert (one.job_id, two.job_id) == (1, 2)
                first.commit()
                second.commit()


@pytest.mark.postgres
def test_a_cancel_decided_on_a_stale_read_cannot_undo_a_success(tmp_path: Path) -> None:
    require_postgres()
    with postgres_database() as url:
        for database in _seeded(Settings(data_dir=tmp_path, database_url=url)):
            api = database.session("write")
            with api.begin():
                job = api.get(Job, 1)  # the API read the job while it was queued
                assert job.state == JobState.QUEUED
                with database.transaction() as worker:  # meanwhile a worker claims it
                    claim = claims.claim_next(worker, "w1", lease_s=LEASE_S, max_attempts=3)
                with database.transaction() as worker:  # ... and completes it
                    claims.complete(worker, claim, "w1", _trajectory(claim))
                with pytest.raises(Conflict, match="already succeeded"):
                    claims.request_cancel(api, job)
            api.close()
            with database.session() as session:
                assert session.get(Job, 1).state == JobState.SUCCEEDED


@pytest.mark.postgres
def test_leases_run_on_the_database_clock_not_the_workers(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    require_postgres()
    with postgres_database() as url:
        for database in _seeded(Settings(data_dir=tmp_path, database_url=url)):
            first = _claim(database, "w1")
            ahead = utc_now() + timedelta(hours=1)  # a worker whose clock runs an hour fast
            monkeypatch.setattr(claims, "utc_now", lambda ahead=ahead: ahead)
            second = _claim(database, "w-fast")
            assert second is not None and second.job_id != first.job_id, "lease stolen"
            assert _claim(database, "w-fast") is None  # both leases are live by the database
            with database.session() as session:
                expiry = session.get(Job, second.job_id).lease_expires_at
            assert expiry < utc_now() + timedelta(seconds=LEASE_S + 60) < ahead
