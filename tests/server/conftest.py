"""Fixtures of the service tests: real SQLite files, PostgreSQL, uvicorn and workers."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from service_harness import Service, postgres_database, postgres_reason, prepare_service


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Service]:
    """A running API server (no worker) on a fresh SQLite file, shared by a test module."""
    svc = prepare_service(tmp_path_factory.mktemp("svc"))
    svc.start_server()
    yield svc
    svc.stop()


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def queue_service(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Service]:
    """A running API server on SQLite or on the real PostgreSQL; workers started by tests."""
    if request.param == "sqlite":
        svc = prepare_service(tmp_path)
        svc.start_server()
        yield svc
        svc.stop()
        return
    reason = postgres_reason()
    if reason:
        pytest.skip(reason)
    with postgres_database() as url:
        svc = prepare_service(tmp_path, url)
        svc.start_server()
        yield svc
        svc.stop()
