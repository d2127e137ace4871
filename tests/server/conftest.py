"""Fixtures of the service tests: real SQLite files, PostgreSQL, uvicorn and workers."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from service_harness import Service, postgres_database, prepare_service, require_postgres
from sqlalchemy import update

from server.models import Job, JobState


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Service]:
    """A running API server (no worker) on a fresh SQLite file, shared by a test module."""
    svc = prepare_service(tmp_path_factory.mktemp("svc"))
    svc.start_server()
    yield svc
    svc.stop()


@pytest.fixture(
    scope="module", params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)]
)
def queue_server(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Service]:
    """A running API server on SQLite or on the real PostgreSQL, shared by a module."""
    data_dir = tmp_path_factory.mktemp(f"queue-{request.param}")
    if request.param == "sqlite":
        svc = prepare_service(data_dir)
        svc.start_server()
        yield svc
        svc.stop()
        return
    require_postgres()
    with postgres_database() as url:
        svc = prepare_service(data_dir, url)
        svc.start_server()
        yield svc
        svc.stop()


@pytest.fixture
def queue_service(queue_server: Service, tmp_path: Path) -> Iterator[Service]:
    """The module's queue server with a fresh ledger; workers started by the test.

    Afterwards every worker is killed and every unfinished job cancelled, so the next test
    starts with an empty queue.
    """
    queue_server.env["EXO_TEST_LEDGER"] = str(tmp_path / "ledger.txt")
    yield queue_server
    queue_server.stop_workers()
    db = queue_server.database()
    with db.transaction() as session:
        session.execute(
            update(Job)
            .where(Job.state.in_([JobState.QUEUED, JobState.RUNNING]))
            .values(state=JobState.CANCELLED, lease_token=None, lease_owner=None)
        )
    db.dispose()
